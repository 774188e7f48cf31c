//! The layers the folders show, checked on the sources of every crate: the core (math and
//! agent) never reaches the lab, the front ends, files, threads or plotting; the math has no
//! `unsafe`; the lab never reaches the C ABI; the FMU never reaches the C ABI or the lab; and
//! within each crate no two modules import each other, directly or through others.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const SRC: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/src");
const FMU_SRC: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/fmu/src");
const FMI2_SRC: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/fmu/fmi2/src");
const FMI3_SRC: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/fmu/fmi3/src");
const PYTHON_SRC: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/python/src");

/// The core: the math and the agent over it.
const CORE: [&str; 15] = [
    "agent",
    "any_agent.rs",
    "budget.rs",
    "config",
    "dynamics.rs",
    "error.rs",
    "estimate",
    "explore",
    "finite.rs",
    "gaussian.rs",
    "human",
    "nn",
    "output.rs",
    "safety",
    "lib.rs",
];

/// The math: pure functions of numbers, with no reason for `unsafe`.
const MATH: [&str; 9] = [
    "estimate",
    "safety",
    "explore",
    "dynamics.rs",
    "human",
    "nn",
    "budget.rs",
    "finite.rs",
    "gaussian.rs",
];

/// What core code must not mention (lib.rs declares the other layers, nothing more).
const FORBIDDEN: [&str; 8] = [
    "crate::lab",
    "crate::capi",
    "crate::files",
    "std::fs",
    "std::thread",
    "std::net",
    "std::process",
    "svg",
];

/// The .rs files of `entries` (files or folders) under `root`.
fn files_of(root: &str, entries: &[&str]) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for entry in entries {
        let p = Path::new(root).join(entry);
        if p.is_dir() {
            rust_files(&p, &mut files);
        } else {
            assert!(p.is_file(), "{} does not exist", p.display());
            files.push(p);
        }
    }
    files
}

/// Every "`file` mentions `word`" for the `words` that the code of `files` contains.
fn mentions(files: &[PathBuf], words: &[&str]) -> Vec<String> {
    let mut bad = Vec::new();
    for f in files {
        let text = code(f);
        for word in words {
            if text.contains(word) {
                bad.push(format!("{} mentions {word}", f.display()));
            }
        }
    }
    bad
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// Code without comments (doc comments may name other layers).
fn code(path: &Path) -> String {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn the_core_reaches_no_lab_front_end_file_thread_or_plot() {
    let files = files_of(SRC, &CORE);
    assert!(files.len() > 20, "{} core files", files.len());
    let mut bad = Vec::new();
    for f in &files {
        let text = code(f);
        for word in FORBIDDEN {
            let allowed = f.ends_with("lib.rs") && word != "std::fs" && word != "std::thread";
            if text.contains(word) && !allowed {
                bad.push(format!("{} mentions {word}", f.display()));
            }
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
}

#[test]
fn the_math_has_no_unsafe_code() {
    let files = files_of(SRC, &MATH);
    assert!(files.len() > 15, "{} math files", files.len());
    let bad = mentions(&files, &["unsafe"]);
    assert!(bad.is_empty(), "{bad:#?}");
}

#[test]
fn the_lab_never_reaches_the_c_abi() {
    let files = files_of(SRC, &["lab"]);
    assert!(files.len() > 10, "{} lab files", files.len());
    let bad = mentions(&files, &["crate::capi"]);
    assert!(bad.is_empty(), "{bad:#?}");
}

#[test]
fn the_fmu_never_reaches_the_c_abi_or_the_lab() {
    let mut files = files_of(FMU_SRC, &[""]);
    files.extend(files_of(FMI2_SRC, &[""]));
    files.extend(files_of(FMI3_SRC, &[""]));
    assert!(files.len() > 25, "{} FMU files", files.len());
    let bad = mentions(&files, &["safehri::capi", "safehri::lab"]);
    assert!(bad.is_empty(), "{bad:#?}");
}

/// The version-neutral instance names no standard in its code (comments may): its types,
/// modes and logger serve FMI 2.0 and FMI 3.0 alike, and neither glue reaches the other.
#[test]
fn the_fmu_instance_is_version_neutral_and_the_glues_are_apart() {
    let files = files_of(FMU_SRC, &[""]);
    assert!(files.len() > 10, "{} neutral FMU files", files.len());
    let bad = mentions(&files, &["fmi2", "Fmi2", "FMI2", "fmi3", "Fmi3", "FMI3"]);
    assert!(bad.is_empty(), "{bad:#?}");
    let fmi2 = files_of(FMI2_SRC, &[""]);
    let fmi3 = files_of(FMI3_SRC, &[""]);
    assert!(fmi2.len() > 5 && fmi3.len() > 5);
    assert!(mentions(&fmi2, &["safehri_fmi3"]).is_empty());
    assert!(mentions(&fmi3, &["safehri_fmi2"]).is_empty());
}

#[test]
fn python_never_reaches_the_c_abi() {
    let files = files_of(PYTHON_SRC, &[""]);
    assert!(files.len() >= 5, "{} Python files", files.len());
    let bad = mentions(&files, &["safehri::capi"]);
    assert!(bad.is_empty(), "{bad:#?}");
}

/// The module (as a path under `root`, without .rs or /mod.rs) that file `f` is.
fn module_of(root: &str, f: &Path) -> String {
    let rel = f.strip_prefix(root).unwrap().with_extension("");
    let s = rel.to_string_lossy().replace('\\', "/");
    s.strip_suffix("/mod").unwrap_or(&s).to_string()
}

#[test]
fn no_two_modules_import_each_other() {
    no_cycle_in(SRC, 20);
}

#[test]
fn no_two_modules_of_the_fmu_import_each_other() {
    no_cycle_in(FMU_SRC, 5);
    no_cycle_in(FMI2_SRC, 5);
    no_cycle_in(FMI3_SRC, 5);
}

#[test]
fn no_two_modules_of_python_import_each_other() {
    no_cycle_in(PYTHON_SRC, 2);
}

/// Fails on a cycle of `crate::` imports among the modules of the crate at `root`, which has
/// more than `min_edges` modules with imports (so that a parse that sees none fails).
fn no_cycle_in(root: &str, min_edges: usize) {
    let mut files = Vec::new();
    rust_files(Path::new(root), &mut files);
    let modules: BTreeSet<String> = files.iter().map(|f| module_of(root, f)).collect();
    // Edges: `crate::a::b::...` in module m names the longest module a/b that exists.
    let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for f in &files {
        let m = module_of(root, f);
        let text = code(f);
        for (i, _) in text.match_indices("crate::") {
            let path: String = text[i + 7..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
                .collect();
            let parts: Vec<&str> = path.split("::").filter(|p| !p.is_empty()).collect();
            let target = (1..=parts.len())
                .rev()
                .map(|n| parts[..n].join("/"))
                .find(|t| modules.contains(t));
            if let Some(t) = target {
                // A module may use its own submodules and its parent's items.
                if t != m && !t.starts_with(&format!("{m}/")) && !m.starts_with(&format!("{t}/")) {
                    edges.entry(m.clone()).or_default().insert(t);
                }
            }
        }
    }
    assert!(
        edges.len() > min_edges,
        "{root}: {} modules with imports",
        edges.len()
    );
    // Depth-first search for a cycle.
    fn visit(
        m: &str,
        edges: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        match state.get(m) {
            Some(1) => {
                let start = stack.iter().position(|s| s == m).unwrap();
                let mut cycle = stack[start..].to_vec();
                cycle.push(m.to_string());
                return Some(cycle);
            }
            Some(2) => return None,
            _ => {}
        }
        state.insert(m.to_string(), 1);
        stack.push(m.to_string());
        for t in edges.get(m).into_iter().flatten() {
            if let Some(c) = visit(t, edges, state, stack) {
                return Some(c);
            }
        }
        stack.pop();
        state.insert(m.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for m in edges.keys() {
        if let Some(cycle) = visit(m, &edges, &mut state, &mut Vec::new()) {
            panic!("module cycle: {}", cycle.join(" -> "));
        }
    }
}
