//! The docs say what the code does: the defaults block of docs/configuration.md is what
//! `safehri config` prints, docs/settings.md is `safehri config --reference`, and the README
//! states the Rust version the locked dependencies need.

/// The text of `doc_file` (under the crate root) between `begin` and `end`.
fn block(doc_file: &str, begin: &str, end: &str) -> String {
    let doc = std::fs::read_to_string(format!("{}/{doc_file}", env!("CARGO_MANIFEST_DIR")))
        .unwrap_or_else(|e| panic!("{doc_file}: {e}"));
    let start = doc
        .find(begin)
        .unwrap_or_else(|| panic!("{doc_file}: no {begin:?}"))
        + begin.len();
    let stop = doc[start..]
        .find(end)
        .unwrap_or_else(|| panic!("{doc_file}: no {end:?}"))
        + start;
    doc[start..stop].to_string()
}

#[test]
fn readme_config_block_matches_the_defaults() {
    assert_eq!(
        block(
            "docs/configuration.md",
            "<!-- config:begin -->\n```toml\n",
            "```\n<!-- config:end -->"
        ),
        safehri::Config::default().to_toml(),
        "docs/configuration.md defaults are stale: paste `safehri config`"
    );
}

/// The `rust-version` of every crate of the workspace (python/'s included) is
/// exactly the newest one its locked dependencies state (normal and build dependencies, as
/// cargo resolves them for x86_64 Linux), and the README says both numbers users meet: the
/// crate's and the repository's. A dependency update that needs a newer Rust fails here, with
/// the dependency named, before a user on an older toolchain finds out.
#[test]
fn every_crate_states_the_rust_version_its_locked_dependencies_need() {
    use serde_json::Value;
    let root = env!("CARGO_MANIFEST_DIR");
    let version = |v: &Value| -> Option<(u64, u64)> {
        let mut parts = v.as_str()?.split('.').map(|p| p.parse::<u64>().unwrap());
        Some((parts.next()?, parts.next().unwrap_or(0)))
    };
    let mut needed_by = std::collections::BTreeMap::new();
    let manifest = "Cargo.toml";
    let out = std::process::Command::new(env!("CARGO"))
        .args(["metadata", "--format-version", "1", "--locked"])
        .args([
            "--filter-platform",
            "x86_64-unknown-linux-gnu",
            "--manifest-path",
        ])
        .arg(format!("{root}/{manifest}"))
        .output()
        .expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "cargo metadata for {manifest}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: Value = serde_json::from_slice(&out.stdout).unwrap();
    let package = |id: &str| {
        meta["packages"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["id"] == id)
            .unwrap()
            .clone()
    };
    let nodes = meta["resolve"]["nodes"].as_array().unwrap();
    let node = |id: &str| nodes.iter().find(|n| n["id"] == id).unwrap().clone();
    for member in meta["workspace_members"].as_array().unwrap() {
        let member = member.as_str().unwrap();
        let (mut seen, mut stack) = (std::collections::BTreeSet::new(), vec![member.to_owned()]);
        while let Some(id) = stack.pop() {
            for dep in node(&id)["deps"].as_array().unwrap() {
                let runtime = dep["dep_kinds"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .any(|k| k["kind"] != "dev");
                let pkg = dep["pkg"].as_str().unwrap().to_owned();
                if runtime && seen.insert(pkg.clone()) {
                    stack.push(pkg);
                }
            }
        }
        let needed = seen
            .iter()
            .filter_map(|id| {
                let p = package(id);
                version(&p["rust_version"]).map(|v| (v, p["name"].as_str().unwrap().to_owned()))
            })
            .max()
            .expect("some dependency states a rust-version");
        let me = package(member);
        let name = me["name"].as_str().unwrap().to_owned();
        assert_eq!(
            version(&me["rust_version"]),
            Some(needed.0),
            "{name} ({manifest}) states rust-version {}, its dependency {} needs {}.{}",
            me["rust_version"],
            needed.1,
            needed.0 .0,
            needed.0 .1
        );
        needed_by.insert(name, needed.0);
    }
    let crate_version = needed_by["safehri"];
    let repository = needed_by.values().max().copied().unwrap();
    let readme = std::fs::read_to_string(format!("{root}/README.md")).unwrap();
    let said = format!(
        "a Rust toolchain, {}.{} or newer (the `safehri` crate alone: {}.{};",
        repository.0, repository.1, crate_version.0, crate_version.1
    );
    assert!(readme.contains(&said), "README.md should say: {said}");
}

/// docs/settings.md's table is `safehri config --reference` (the settings reference of
/// src/config/reference.rs): regenerate it when a setting, its default or its check changes.
#[test]
fn the_settings_reference_page_is_fresh() {
    assert_eq!(
        block(
            "docs/settings.md",
            "<!-- settings:begin (generated by `safehri config --reference`) -->\n",
            "<!-- settings:end -->"
        ),
        safehri::config::reference::markdown(),
        "docs/settings.md is stale: paste `safehri config --reference`"
    );
}
