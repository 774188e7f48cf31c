//! Wider vectors for the hot kernels where the CPU has them (x86-64 with AVX2 and FMA): the
//! same arithmetic in the same order, so the same bits on every machine, in about half the
//! instructions of the baseline's 2-wide SSE2.
//!
//! Why the bits do not change: Rust never contracts a * b + c into one fused rounding and
//! never reorders a floating-point sum, whatever the target features; a kernel's wide clone
//! is the portable source compiled once more with 4-wide registers allowed, so every lane
//! computes what the portable loop computes, in the same order. The tests compare the
//! estimator's kernels' two clones bit for bit on random inputs (`estimate::rls`), and whole
//! runs of both models with each objective, which pass through every kernel, output for output
//! with and without the clones (`lab::bench`).
//!
//! A kernel is three functions: `name` dispatches, `name_wide` is the clone
//! (`#[target_feature]`, no body of its own), both made by `wide_kernel!`, and `name_portable`
//! the body (`#[inline(always)]`, so that it is compiled into the clone). Written with std's
//! `is_x86_feature_detected!` rather than a multiversioning crate: the tests need the
//! portable clone by name, which such crates keep private.

/// Whether this CPU runs the wide clones (AVX2 and FMA; detected once, then an atomic load).
#[inline]
pub fn available() -> bool {
    #[cfg(test)]
    if tests::PORTABLE_ONLY.with(|p| p.get()) {
        return false;
    }
    detected()
}

#[cfg(target_arch = "x86_64")]
#[inline]
fn detected() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

#[cfg(not(target_arch = "x86_64"))]
#[inline]
fn detected() -> bool {
    false
}

/// `$wide` where the CPU runs it, else `$portable` (the same value, bit for bit).
macro_rules! wide_or_portable {
    ($wide:expr, $portable:expr) => {
        if $crate::wide::available() {
            // SAFETY: `available` checked that this CPU runs AVX2 and FMA code (on other
            // architectures it is false and the clones have no target features).
            #[allow(unused_unsafe)]
            unsafe {
                $wide
            }
        } else {
            $portable
        }
    };
}
pub(crate) use wide_or_portable;

/// A kernel's dispatcher `$name` and its wide clone `$wide`, over the portable body
/// `$portable` (written beside it as an ordinary `#[inline(always)]` function or method of the
/// same signature, so that rustfmt and the compiler see it as any other code):
///
/// ```ignore
/// wide_kernel! {
///     /// Docs of the dispatcher.
///     pub fn norm(&self, x: &V) -> f64 = norm_wide / norm_portable;
/// }
/// ```
macro_rules! wide_kernel {
    ($(#[$m:meta])* $vis:vis fn $name:ident(&$s:ident $(, $arg:ident: $ty:ty)* $(,)?)
        $(-> $ret:ty)? = $wide:ident / $portable:ident;) => {
        $(#[$m])*
        $vis fn $name(&$s $(, $arg: $ty)*) $(-> $ret)? {
            $crate::wide::wide_or_portable!($s.$wide($($arg),*), $s.$portable($($arg),*))
        }

        #[cfg_attr(target_arch = "x86_64", target_feature(enable = "avx2,fma"))]
        fn $wide(&$s $(, $arg: $ty)*) $(-> $ret)? {
            $s.$portable($($arg),*)
        }
    };
    ($(#[$m:meta])* $vis:vis fn $name:ident(&mut $s:ident $(, $arg:ident: $ty:ty)* $(,)?)
        $(-> $ret:ty)? = $wide:ident / $portable:ident;) => {
        $(#[$m])*
        $vis fn $name(&mut $s $(, $arg: $ty)*) $(-> $ret)? {
            $crate::wide::wide_or_portable!($s.$wide($($arg),*), $s.$portable($($arg),*))
        }

        #[cfg_attr(target_arch = "x86_64", target_feature(enable = "avx2,fma"))]
        fn $wide(&mut $s $(, $arg: $ty)*) $(-> $ret)? {
            $s.$portable($($arg),*)
        }
    };
    ($(#[$m:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?)
        $(-> $ret:ty)? = $wide:ident / $portable:ident;) => {
        $(#[$m])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            $crate::wide::wide_or_portable!($wide($($arg),*), $portable($($arg),*))
        }

        #[cfg_attr(target_arch = "x86_64", target_feature(enable = "avx2,fma"))]
        fn $wide($($arg: $ty),*) $(-> $ret)? {
            $portable($($arg),*)
        }
    };
}
pub(crate) use wide_kernel;

#[cfg(test)]
pub(crate) mod tests {
    use std::cell::Cell;

    thread_local! {
        /// Set by `portable_only` in this thread only (tests run in parallel threads).
        pub(super) static PORTABLE_ONLY: Cell<bool> = const { Cell::new(false) };
    }

    /// `f` with the wide clones turned off in this thread.
    pub(crate) fn portable_only<T>(f: impl FnOnce() -> T) -> T {
        PORTABLE_ONLY.with(|p| p.set(true));
        let out = f();
        PORTABLE_ONLY.with(|p| p.set(false));
        out
    }

    #[test]
    fn portable_only_turns_the_wide_clones_off_and_back_on() {
        let here = super::available();
        assert!(!portable_only(super::available));
        assert_eq!(super::available(), here);
    }
}
