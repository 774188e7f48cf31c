//! The checked-in C header is what cbindgen generates from the sources today, and every item
//! in it is documented. `SAFEHRI_BLESS=1 cargo test --release --test header` rewrites it.
#![cfg(feature = "capi")]

use std::path::Path;

fn generate() -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(root.join("cbindgen.toml")).expect("cbindgen.toml");
    let bindings = cbindgen::Builder::new()
        .with_config(config)
        .with_src(root.join("src/capi/mod.rs"))
        .generate()
        .expect("cbindgen generates the header");
    let mut out = Vec::new();
    bindings.write(&mut out);
    String::from_utf8(out).expect("UTF-8 header")
}

#[test]
fn checked_in_header_is_fresh() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("include/safehri.h");
    let fresh = generate();
    if std::env::var_os("SAFEHRI_BLESS").is_some() {
        std::fs::write(&path, &fresh).expect("write include/safehri.h");
    }
    let current = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        current == fresh,
        "include/safehri.h is stale: regenerate it with \
         `SAFEHRI_BLESS=1 cargo test --release --test header` and commit it"
    );
}

/// Lines that declare something (function, type, field, constant, enum value).
fn declarations(header: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut in_comment = false;
    for (i, raw) in header.lines().enumerate() {
        let line = raw.trim();
        if in_comment {
            in_comment = !line.contains("*/");
            continue;
        }
        if line.starts_with("/*") {
            in_comment = !line.contains("*/");
            continue;
        }
        let boring = line.is_empty()
            || line.starts_with('#')
            || line.starts_with('}')
            || line.starts_with("extern \"C\"")
            || line == "{";
        if !boring {
            out.push((i, line));
        }
    }
    out
}

#[test]
fn every_declaration_has_a_doc_comment_and_the_header_has_its_guards() {
    let header = generate();
    assert!(header.contains("#ifndef SAFEHRI_H") && header.contains("#define SAFEHRI_H"));
    assert!(header.contains("extern \"C\" {"));
    let lines: Vec<&str> = header.lines().collect();
    let mut checked = 0;
    for (i, decl) in declarations(&header) {
        // Continuation lines of a multi-line prototype carry no doc of their own.
        let prev = lines[..i]
            .iter()
            .rev()
            .find(|l| !l.trim().is_empty())
            .map(|l| l.trim());
        let continuation = prev.is_some_and(|p| p.ends_with(',') && !p.ends_with("*/"))
            && !decl.contains('(')
            && !decl.ends_with('{');
        if continuation {
            continue;
        }
        let documented = prev.is_some_and(|p| p.ends_with("*/"));
        assert!(documented, "line {}: `{decl}` has no doc comment", i + 1);
        checked += 1;
    }
    assert!(checked > 60, "only {checked} declarations found");
    // Only the two handles are opaque: every struct passed by value is fully defined.
    for line in header
        .lines()
        .filter(|l| l.starts_with("typedef struct") && l.ends_with(';'))
    {
        assert!(
            line == "typedef struct SafeHriAgent SafeHriAgent;"
                || line == "typedef struct SafeHriConfig SafeHriConfig;",
            "unexpected opaque type: {line}"
        );
    }
    for name in [
        "safehri_agent_step",
        "safehri_last_error",
        "SAFEHRI_ABI_VERSION",
    ] {
        assert!(header.contains(name), "{name} missing");
    }
}
