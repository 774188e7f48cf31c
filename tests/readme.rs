//! The defaults block of docs/configuration.md is exactly what `safehri config` prints (one
//! source of truth).

#[test]
fn readme_config_block_matches_the_defaults() {
    let readme = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/docs/configuration.md"
    ))
    .unwrap();
    let start = readme
        .find("<!-- config:begin -->\n```toml\n")
        .expect("config block start")
        + "<!-- config:begin -->\n```toml\n".len();
    let end = readme[start..]
        .find("```\n<!-- config:end -->")
        .expect("config block end")
        + start;
    assert_eq!(
        &readme[start..end],
        safehri::Config::default().to_toml(),
        "docs/configuration.md defaults are stale: paste `safehri config`"
    );
}
