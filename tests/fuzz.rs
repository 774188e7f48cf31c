//! Seeded fuzzing in the suite: config text (random and mutated TOML and
//! JSON), saved-state decoding (random and mutated bytes) and random C ABI call sequences
//! (NULLs, NaN and infinities, wrong sizes). Asserted: nothing panics (or, across the ABI,
//! reports SAFEHRI_STATUS_PANIC), every OK step has finite outputs, and after any error the
//! handle still steps. Seeds are fixed, so a failure reproduces; SAFEHRI_FUZZ_ROUNDS scales
//! the rounds for longer runs.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safehri::any_agent::{AnyAgent, FlatInput};
use safehri::capi::*;
use safehri::config::{Config, HumanModelKind, Strategy};
use std::ffi::CString;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr;
use SafeHriStatus::*;

fn rounds(default: usize) -> usize {
    std::env::var("SAFEHRI_FUZZ_ROUNDS")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
        .map_or(default, |k| default * k)
}

const EDGES: [f64; 14] = [
    0.0,
    -0.0,
    5e-324,
    1e-300,
    1e-12,
    1.0,
    -1.0,
    1e6,
    1e9,
    1e300,
    f64::MAX,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::NAN,
];

fn value(rng: &mut ChaCha8Rng) -> f64 {
    match rng.random_range(0..4) {
        0 => EDGES[rng.random_range(0..EDGES.len())],
        1 => rng.random_range(-10.0..10.0),
        2 => rng.random_range(-1e7..1e7),
        _ => f64::from_bits(rng.random()),
    }
}

/// Text with random edits: bytes flipped, inserted, deleted, a number replaced.
fn mutate_text(base: &str, rng: &mut ChaCha8Rng) -> String {
    let mut b = base.as_bytes().to_vec();
    for _ in 0..rng.random_range(1..6) {
        if b.is_empty() {
            break;
        }
        let i = rng.random_range(0..b.len());
        match rng.random_range(0..5) {
            0 => b[i] = rng.random(),
            1 => {
                let alphabet = b"=[]{}\".,-+e0123456789\n#";
                b.insert(i, alphabet[rng.random_range(0..alphabet.len())]);
            }
            2 => {
                let end = (i + rng.random_range(1..20)).min(b.len());
                b.drain(i..end);
            }
            3 => {
                let n = format!("{:e}", value(rng));
                b.splice(i..i, n.bytes());
            }
            _ => {
                let end = (i + rng.random_range(1..40)).min(b.len());
                let chunk = b[i..end].to_vec();
                b.splice(i..i, chunk);
            }
        }
    }
    String::from_utf8_lossy(&b).into_owned()
}

/// Text with one number or more replaced by random or edge values (syntax kept, so the
/// validation, not the parser, is what the text meets).
fn replace_numbers(base: &str, rng: &mut ChaCha8Rng) -> String {
    let b = base.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts =
            b[i].is_ascii_digit() || (b[i] == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit));
        let after_word = i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
        if starts && !after_word {
            let j = i
                + 1
                + b[i + 1..]
                    .iter()
                    .take_while(|c| c.is_ascii_digit() || b".eE+-".contains(c))
                    .count();
            spans.push((i, j));
            i = j;
        } else {
            i += 1;
        }
    }
    let Some(&(a, z)) = spans.get(rng.random_range(0..spans.len().max(1))) else {
        return base.to_string();
    };
    let v = value(rng);
    let repl = if rng.random() {
        format!("{}", rng.random_range(0..40))
    } else if v.is_finite() {
        format!("{v:e}")
    } else {
        "1e999".to_string()
    };
    let mut text = base.to_string();
    text.replace_range(a..z, &repl);
    // Sometimes more than one (the spans move, so look again).
    if rng.random_range(0..3) == 0 {
        replace_numbers(&text, rng)
    } else {
        text
    }
}

fn flat_input(agent: &AnyAgent, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let d = agent.dim();
    let robot = (0..2 * d).map(|_| rng.random_range(-5.0..5.0)).collect();
    let goal = (0..d).map(|_| rng.random_range(-5.0..5.0)).collect();
    let humans = (0..agent.humans() * 3 * d)
        .map(|_| rng.random_range(-5.0..5.0))
        .collect();
    (robot, goal, humans)
}

/// Steps `agent` a few times from random in-range inputs: every Ok step is finite.
fn step_finite(agent: &mut AnyAgent, rng: &mut ChaCha8Rng, steps: usize) {
    for _ in 0..steps {
        let (robot, goal, humans) = flat_input(agent, rng);
        let reference = vec![0.5; agent.dim()];
        let input = FlatInput {
            present: &[],
            goal_known: &[],
            robot: &robot,
            robot_goal: &goal,
            humans: &humans,
            external_reference: Some(&reference),
        };
        if let Ok(o) = agent.step(&input) {
            let exploring = matches!(
                agent.config().explore.strategy,
                Strategy::RiskSeeking | Strategy::RiskAverse
            );
            let mut v = vec![o.phi, o.distance, o.lambda_sea, o.reachable_set];
            v.extend(o.u.iter().chain(&o.reference));
            if exploring {
                v.extend([o.objective, o.objective_neutral]);
            }
            for i in 0..agent.humans() {
                let h = agent.human(i).unwrap();
                v.extend(
                    h.predicted
                        .iter()
                        .chain(&h.covariance)
                        .chain(&h.predicted_std),
                );
                v.extend([h.prediction_error, h.theta_uncertainty]);
            }
            assert!(
                v.iter().all(|x| x.is_finite()),
                "an Ok step is not finite: {o:?}"
            );
        }
    }
}

#[test]
fn fuzz_config_text() {
    let mut rng = ChaCha8Rng::seed_from_u64(0xC0F1);
    let mut bases = vec![Config::default(), Config::paper()];
    let mut spatial = Config {
        dim: 3,
        humans: 2,
        ..Config::default()
    };
    spatial.explore.strategy = Strategy::RiskSeeking;
    bases.push(spatial);
    bases.push(Config {
        model: HumanModelKind::Mlp,
        ..Config::default()
    });
    let (mut parsed, mut stepped) = (0, 0);
    for round in 0..rounds(3000) {
        let base = &bases[round % bases.len()];
        let toml = round % 2 == 0;
        let text = if toml {
            base.to_toml()
        } else {
            serde_json::to_string(base).unwrap()
        };
        let text = match rng.random_range(0..10) {
            0 => (0..rng.random_range(0..200))
                .map(|_| rng.random::<u8>() as char)
                .collect(),
            1..=3 => mutate_text(&text, &mut rng),
            _ => replace_numbers(&text, &mut rng),
        };
        let result = catch_unwind(|| {
            if toml {
                Config::from_toml(&text)
            } else {
                Config::from_json(&text)
            }
        })
        .unwrap_or_else(|_| panic!("parsing panicked on {text:?}"));
        let Ok(config) = result else { continue };
        parsed += 1;
        // A path the fuzz wrote is read like any other (errors are fine, blocking is not:
        // the file reader refuses what is not a regular file).
        let built = catch_unwind(|| safehri::files::agent_for(config.clone()))
            .unwrap_or_else(|_| panic!("building panicked on {text:?}"));
        if let Ok(mut agent) = built {
            stepped += 1;
            let r = catch_unwind(AssertUnwindSafe(|| step_finite(&mut agent, &mut rng, 3)));
            assert!(
                r.is_ok(),
                "stepping panicked or was not finite for {text:?}"
            );
        }
    }
    eprintln!("config fuzz: {parsed} parsed, {stepped} stepped");
    assert!(
        parsed > 500 && stepped > 500,
        "{parsed} parsed, {stepped} stepped"
    );
}

#[test]
fn fuzz_state_decoding() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x57A7E);
    let mut states = Vec::new();
    for (dim, humans, model) in [
        (2, 1, HumanModelKind::Linear),
        (3, 2, HumanModelKind::Linear),
        (2, 1, HumanModelKind::Mlp),
    ] {
        let mut c = Config {
            dim,
            humans,
            model,
            ..Config::default()
        };
        c.explore.strategy = Strategy::RiskSeeking;
        let mut a = AnyAgent::new(c).unwrap();
        step_finite(&mut a, &mut rng, 3);
        states.push(a.to_bytes());
    }
    let mut restored = 0;
    for round in 0..rounds(20_000) {
        let base = &states[round % states.len()];
        let mut b = base.clone();
        match rng.random_range(0..6) {
            0 => {
                let i = rng.random_range(0..b.len());
                b[i] ^= 1 << rng.random_range(0..8);
            }
            1 => {
                for _ in 0..rng.random_range(1..20) {
                    let i = rng.random_range(0..b.len());
                    b[i] = rng.random();
                }
            }
            2 => b.truncate(rng.random_range(0..b.len())),
            3 => b.extend((0..rng.random_range(1..64)).map(|_| rng.random::<u8>())),
            4 => {
                b = (0..rng.random_range(0..256))
                    .map(|_| rng.random())
                    .collect();
                if rng.random() {
                    b.splice(0..0, base[..8].iter().copied());
                }
            }
            _ => {
                // Re-checksummed damage: past the CRC, the consistency checks must hold.
                let i = rng.random_range(8..b.len() - 4);
                b[i] ^= 1 << rng.random_range(0..8);
                let n = b.len() - 4;
                let crc = crc32fast::hash(&b[..n]);
                b[n..].copy_from_slice(&crc.to_le_bytes());
            }
        }
        let r = catch_unwind(|| AnyAgent::from_bytes(&b)).expect("decoding panicked");
        if let Ok(mut a) = r {
            restored += 1;
            let ok = catch_unwind(AssertUnwindSafe(|| step_finite(&mut a, &mut rng, 2)));
            assert!(
                ok.is_ok(),
                "a restored state stepped non-finite or panicked"
            );
        }
    }
    // Only undamaged or re-checksummed bytes restore.
    assert!(restored > 0);
}

const PATHS: [&str; 12] = [
    "dt",
    "humans",
    "dim",
    "safety.d_min",
    "estimator.forgetting",
    "estimator.w_var",
    "explore.grid",
    "explore.samples",
    "robot.u_max",
    "human.gamma",
    "nope",
    "",
];

const CHANNELS: [&str; 6] = ["u", "distance", "human_pred", "objective", "bogus", ""];

struct Abi {
    rng: ChaCha8Rng,
    configs: Vec<*mut SafeHriConfig>,
    agents: Vec<*mut SafeHriAgent>,
    saved: Vec<Vec<u8>>,
}

impl Abi {
    fn pick_agent(&mut self) -> *mut SafeHriAgent {
        if self.agents.is_empty() || self.rng.random_range(0..30) == 0 {
            ptr::null_mut()
        } else {
            self.agents[self.rng.random_range(0..self.agents.len())]
        }
    }

    fn pick_config(&mut self) -> *mut SafeHriConfig {
        if self.configs.is_empty() || self.rng.random_range(0..30) == 0 {
            ptr::null_mut()
        } else {
            self.configs[self.rng.random_range(0..self.configs.len())]
        }
    }

    fn dims(agent: *mut SafeHriAgent) -> SafeHriDims {
        // SAFETY: plain old data.
        let mut d: SafeHriDims = unsafe { std::mem::zeroed() };
        assert_eq!(
            unsafe { safehri_agent_dims(agent, &mut d) },
            SAFEHRI_STATUS_OK
        );
        d
    }

    /// One step with in-range inputs, or with damaged ones; OK steps must be finite.
    fn step(&mut self, agent: *mut SafeHriAgent, damaged: bool) -> SafeHriStatus {
        if agent.is_null() {
            return unsafe { safehri_agent_step(agent, ptr::null(), ptr::null_mut()) };
        }
        let d = Self::dims(agent);
        let rng = &mut self.rng;
        let mut robot: Vec<f64> = (0..d.state_len)
            .map(|_| rng.random_range(-5.0..5.0))
            .collect();
        let mut goal: Vec<f64> = (0..d.dim).map(|_| rng.random_range(-5.0..5.0)).collect();
        let mut humans: Vec<f64> = (0..d.humans * d.human_len)
            .map(|_| rng.random_range(-5.0..5.0))
            .collect();
        let reference = vec![0.3; d.dim];
        let mut robot_len = robot.len();
        let mut null_humans = false;
        if damaged {
            match rng.random_range(0..4) {
                0 => robot_len = rng.random_range(0..8),
                1 => {
                    let i = rng.random_range(0..humans.len());
                    humans[i] = value(rng);
                }
                2 => null_humans = true,
                _ => {
                    robot[0] = value(rng);
                    goal[0] = value(rng);
                }
            }
        }
        let obs = SafeHriObservation {
            robot: robot.as_ptr(),
            robot_len: robot_len.min(robot.len()),
            robot_goal: goal.as_ptr(),
            robot_goal_len: goal.len(),
            humans: if null_humans {
                ptr::null()
            } else {
                humans.as_ptr()
            },
            humans_len: humans.len(),
            external_reference: reference.as_ptr(),
            external_reference_len: reference.len(),
        };
        // SAFETY: plain old data.
        let mut out: SafeHriOutput = unsafe { std::mem::zeroed() };
        let s = unsafe { safehri_agent_step(agent, &obs, &mut out) };
        if s == SAFEHRI_STATUS_OK {
            let mut v = vec![
                out.phi,
                out.distance,
                out.lambda_sea,
                out.reachable_set,
                out.prediction_error,
                out.theta_uncertainty,
            ];
            v.extend(out.u.iter().chain(&out.reference).chain(&out.predicted));
            v.extend(out.covariance.iter());
            assert!(v.iter().all(|x| x.is_finite()), "an OK step is not finite");
            assert!(out.interventions <= out.steps);
        }
        s
    }

    /// Every state an agent saves restores, into a new agent and into the agent itself, and
    /// saves again to the same bytes (a checkpoint that cannot be read back is lost data).
    fn saves_restore(agent: *mut SafeHriAgent) {
        if agent.is_null() {
            return;
        }
        let mut len = 0;
        let s = unsafe { safehri_agent_save(agent, ptr::null_mut(), 0, &mut len) };
        assert_eq!(s, SAFEHRI_STATUS_BUFFER_TOO_SMALL);
        let mut buf = vec![0u8; len];
        let s = unsafe { safehri_agent_save(agent, buf.as_mut_ptr(), len, &mut len) };
        assert_eq!(s, SAFEHRI_STATUS_OK);
        let mut copy = ptr::null_mut();
        let s = unsafe { safehri_agent_new_from_state(buf.as_ptr(), len, &mut copy) };
        assert_eq!(
            s,
            SAFEHRI_STATUS_OK,
            "an own save was refused: {:?}",
            unsafe { std::ffi::CStr::from_ptr(safehri_last_error()) }
        );
        let mut again = vec![0u8; len];
        let mut len2 = 0;
        assert_eq!(
            unsafe { safehri_agent_save(copy, again.as_mut_ptr(), len, &mut len2) },
            SAFEHRI_STATUS_OK
        );
        assert_eq!(again[..len2], buf[..], "a restored agent saves other bytes");
        unsafe { safehri_agent_free(copy) };
        assert_eq!(
            unsafe { safehri_agent_restore(agent, buf.as_ptr(), len) },
            SAFEHRI_STATUS_OK
        );
    }

    fn op(&mut self) {
        let which = self.rng.random_range(0..16);
        let s = unsafe {
            match which {
                0 => {
                    let mut c = ptr::null_mut();
                    let s = safehri_config_new_default(&mut c);
                    if s == SAFEHRI_STATUS_OK {
                        self.configs.push(c);
                    }
                    s
                }
                1 => {
                    let base = Config::default().to_toml();
                    let text = mutate_text(&base, &mut self.rng).replace('\0', " ");
                    let text = CString::new(text).unwrap();
                    let mut c = ptr::null_mut();
                    let s = safehri_config_from_toml(text.as_ptr(), &mut c);
                    if s == SAFEHRI_STATUS_OK {
                        self.configs.push(c);
                    } else {
                        assert!(c.is_null());
                    }
                    s
                }
                2 => {
                    let c = self.pick_config();
                    let path = CString::new(PATHS[self.rng.random_range(0..PATHS.len())]).unwrap();
                    let v = value(&mut self.rng);
                    let v = if self.rng.random() {
                        v.round().clamp(-5.0, 40.0)
                    } else {
                        v
                    };
                    safehri_config_set_number(c, path.as_ptr(), v)
                }
                3 => {
                    let c = self.pick_config();
                    let path = CString::new(PATHS[self.rng.random_range(0..PATHS.len())]).unwrap();
                    let mut v = 0.0;
                    safehri_config_get_number(c, path.as_ptr(), &mut v)
                }
                4 => {
                    let c = self.pick_config();
                    let mut a = ptr::null_mut();
                    let s = safehri_agent_new(c, &mut a);
                    if s == SAFEHRI_STATUS_OK && self.agents.len() < 6 {
                        self.agents.push(a);
                    } else if s == SAFEHRI_STATUS_OK {
                        safehri_agent_free(a);
                    }
                    s
                }
                5..=7 => {
                    let a = self.pick_agent();
                    let damaged = self.rng.random_range(0..3) == 0;
                    let s = self.step(a, damaged);
                    Self::saves_restore(a);
                    s
                }
                8 => {
                    let a = self.pick_agent();
                    let cap = self.rng.random_range(0..20_000);
                    let mut buf = vec![0u8; cap];
                    let mut len = 0;
                    let s = safehri_agent_save(a, buf.as_mut_ptr(), cap, &mut len);
                    if s == SAFEHRI_STATUS_OK {
                        buf.truncate(len);
                        self.saved.push(buf);
                    }
                    s
                }
                9 => {
                    let a = self.pick_agent();
                    if self.saved.is_empty() {
                        return;
                    }
                    let mut b = self.saved[self.rng.random_range(0..self.saved.len())].clone();
                    if self.rng.random() {
                        let i = self.rng.random_range(0..b.len());
                        b[i] ^= 1 << self.rng.random_range(0..8);
                    }
                    safehri_agent_restore(a, b.as_ptr(), b.len())
                }
                10 | 11 => {
                    let a = self.pick_agent();
                    if a.is_null() {
                        return;
                    }
                    let d = Self::dims(a);
                    let sigma = which == 11;
                    let want = if sigma {
                        d.sigma_theta_len
                    } else {
                        d.theta_rows * d.theta_cols
                    };
                    let mut v = vec![0.0; want];
                    let s = if sigma {
                        safehri_agent_get_sigma_theta(a, 0, v.as_mut_ptr(), want)
                    } else {
                        safehri_agent_get_theta(a, 0, v.as_mut_ptr(), want)
                    };
                    assert_eq!(s, SAFEHRI_STATUS_OK);
                    match self.rng.random_range(0..4) {
                        0 => v.iter_mut().for_each(|x| *x *= value(&mut self.rng)),
                        1 => {
                            let i = self.rng.random_range(0..v.len());
                            v[i] = value(&mut self.rng);
                        }
                        2 => v.truncate(self.rng.random_range(0..v.len())),
                        _ => v.iter_mut().for_each(|x| *x *= 1.5),
                    }
                    let human = self.rng.random_range(0..3);
                    if sigma {
                        safehri_agent_set_sigma_theta(a, human, v.as_ptr(), v.len())
                    } else {
                        safehri_agent_set_theta(a, human, v.as_ptr(), v.len())
                    }
                }
                12 => {
                    let a = self.pick_agent();
                    match self.rng.random_range(0..4) {
                        0 => safehri_agent_reset(a),
                        1 => safehri_agent_reset_human(a, self.rng.random_range(0..4)),
                        2 => safehri_agent_set_strategy(a, self.rng.random_range(-1..5)),
                        _ => safehri_agent_set_safety_enabled(a, self.rng.random()),
                    }
                }
                13 => {
                    let a = self.pick_agent();
                    let name =
                        CString::new(CHANNELS[self.rng.random_range(0..CHANNELS.len())]).unwrap();
                    let mut v = 0.0;
                    let human = if self.rng.random() {
                        SAFEHRI_ALL_HUMANS
                    } else {
                        0
                    };
                    safehri_output_value(
                        a,
                        name.as_ptr(),
                        human,
                        self.rng.random_range(0..4),
                        &mut v,
                    )
                }
                14 => {
                    let a = self.pick_agent();
                    // SAFETY: plain old data.
                    let mut h: SafeHriHumanOutput = std::mem::zeroed();
                    safehri_agent_human_output(a, self.rng.random_range(0..3), &mut h)
                }
                _ => {
                    // Free something now and then (and keep the pools small).
                    if self.rng.random() && self.configs.len() > 2 {
                        let i = self.rng.random_range(0..self.configs.len());
                        safehri_config_free(self.configs.swap_remove(i));
                    } else if self.agents.len() > 2 {
                        let i = self.rng.random_range(0..self.agents.len());
                        safehri_agent_free(self.agents.swap_remove(i));
                    }
                    SAFEHRI_STATUS_OK
                }
            }
        };
        assert_ne!(s, SAFEHRI_STATUS_PANIC, "op {which}: {:?}", unsafe {
            std::ffi::CStr::from_ptr(safehri_last_error())
        });
        // Errors leave every handle usable: a valid step works (or reports a numerical
        // failure, which also changes nothing).
        if s != SAFEHRI_STATUS_OK && !self.agents.is_empty() {
            let a = self.agents[self.rng.random_range(0..self.agents.len())];
            let t = self.step(a, false);
            assert!(
                matches!(
                    t,
                    SAFEHRI_STATUS_OK | SAFEHRI_STATUS_NUMERICAL | SAFEHRI_STATUS_INVALID_INPUT
                ),
                "after op {which} failed with {s:?}, a valid step gave {t:?}"
            );
        }
    }
}

#[test]
fn fuzz_c_abi_call_sequences() {
    let mut abi = Abi {
        rng: ChaCha8Rng::seed_from_u64(0xAB1),
        configs: Vec::new(),
        agents: Vec::new(),
        saved: Vec::new(),
    };
    for _ in 0..rounds(20_000) {
        abi.op();
    }
    unsafe {
        for a in abi.agents.drain(..) {
            safehri_agent_free(a);
        }
        for c in abi.configs.drain(..) {
            safehri_config_free(c);
        }
    }
}
