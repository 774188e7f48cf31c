//! The network's run-time path allocates nothing: `History::push` / `write_*`, `forward`,
//! `last_hidden` and the candidate fast path (a counting global allocator watches the
//! calling thread).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use safehri::nn::{input_len, robot_columns, History, Mlp, MlpScratch, LAST_HIDDEN};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

#[test]
fn run_time_network_path_allocates_nothing() {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let n_in = input_len(2, 3);
    let net = Mlp::he_init(n_in, [64, 64], 4, &mut rng);
    let mut scratch = MlpScratch::new(&net);
    let mut hist = History::new(2, 3);
    let mut input = vec![0.0; n_in];
    let mut out = [0.0; 4];
    let mut varphi = [0.0; LAST_HIDDEN];
    let cols = robot_columns(2, 3);
    let before = allocations();
    let mut acc = 0.0;
    for k in 0..20 {
        let t = k as f64 * 0.1;
        let x_h = [t, -t, 0.5, 0.1];
        let x_r = [3.0 - t, 1.0, -0.4, 0.0];
        let goal = [4.0, 4.0];
        hist.push(&x_h, &x_r, &goal);
        hist.write_input(&mut input);
        net.forward(&input, &mut scratch, &mut out);
        net.last_hidden(&input, &mut scratch, &mut varphi);
        hist.write_input_with_last(&x_h, &x_r, &goal, &mut input);
        net.first_layer_partial(&input, cols.clone(), &mut scratch);
        for c in 0..10 {
            let values = [
                x_r[0] - x_h[0] + c as f64 * 0.01,
                x_r[1] - x_h[1],
                -0.4,
                0.0,
            ];
            net.last_hidden_from_partial(&values, &mut scratch, &mut varphi);
            net.output_from_hidden(&varphi, &mut out);
            acc += out[0];
        }
    }
    let n = allocations() - before;
    assert!(acc.is_finite());
    assert_eq!(n, 0, "{n} allocations on the run-time network path");
}
