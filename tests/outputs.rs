//! docs/outputs.md lists the output contract's channels exactly as src/output.rs defines
//! them. `SAFEHRI_BLESS=1 cargo test --release --test outputs` rewrites its table.

const BEGIN: &str = "<!-- outputs:begin (generated from src/output.rs) -->\n";
const END: &str = "<!-- outputs:end -->";

#[test]
fn docs_outputs_md_is_the_channel_table() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/outputs.md");
    let doc = std::fs::read_to_string(path).expect("docs/outputs.md");
    let start = doc.find(BEGIN).expect("begin marker") + BEGIN.len();
    let end = doc[start..].find(END).expect("end marker") + start;
    let fresh = safehri::output::markdown_tables();
    if std::env::var_os("SAFEHRI_BLESS").is_some() {
        let updated = format!("{}{fresh}{}", &doc[..start], &doc[end..]);
        std::fs::write(path, updated).unwrap();
        return;
    }
    assert_eq!(
        &doc[start..end],
        fresh,
        "docs/outputs.md is stale: SAFEHRI_BLESS=1 cargo test --release --test outputs"
    );
}
