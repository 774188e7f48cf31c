//! The docs' generated tables are exactly what the code defines: docs/outputs.md lists the
//! output contract's channels (src/output.rs), docs/robustness.md the status codes (the one
//! table, `status_table!` in src/error.rs). `SAFEHRI_BLESS=1 cargo test --release --test
//! outputs` rewrites both.

use safehri::error::STATUS_TABLE;

/// Checks that the block of `doc_file` (under the crate root) between `begin` and `end` is
/// `fresh`, or with SAFEHRI_BLESS set rewrites it; returns the block as checked.
fn generated_block(doc_file: &str, begin: &str, end: &str, fresh: &str) -> String {
    let path = format!("{}/{doc_file}", env!("CARGO_MANIFEST_DIR"));
    let doc = std::fs::read_to_string(&path).expect(doc_file);
    let start = doc.find(begin).expect("begin marker") + begin.len();
    let stop = doc[start..].find(end).expect("end marker") + start;
    if std::env::var_os("SAFEHRI_BLESS").is_some() {
        let updated = format!("{}{fresh}{}", &doc[..start], &doc[stop..]);
        std::fs::write(&path, updated).unwrap();
        return fresh.to_string();
    }
    assert_eq!(
        &doc[start..stop],
        fresh,
        "{doc_file} is stale: SAFEHRI_BLESS=1 cargo test --release --test outputs"
    );
    doc[start..stop].to_string()
}

#[test]
fn docs_outputs_md_is_the_channel_table() {
    generated_block(
        "docs/outputs.md",
        "<!-- outputs:begin (generated from src/output.rs) -->\n",
        "<!-- outputs:end -->",
        &safehri::output::markdown_tables(),
    );
}

/// The status codes as markdown: one row per code, in code order.
fn status_markdown() -> String {
    let mut out = String::from(
        "| code | `Error` | C status | Python exception | meaning |\n| --- | --- | --- | --- | --- |\n",
    );
    let cell = |v: Option<&str>| v.map_or("-".to_string(), |n| format!("`{n}`"));
    for row in STATUS_TABLE {
        out.push_str(&format!(
            "| {} | {} | `{}` | {} | {} |\n",
            row.code,
            cell(row.error),
            row.c_name,
            cell(row.python_exception),
            row.meaning.replace('|', "\\|")
        ));
    }
    out
}

#[test]
fn docs_robustness_md_lists_every_status_code_of_the_table() {
    let block = generated_block(
        "docs/robustness.md",
        "<!-- status:begin (generated from src/error.rs) -->\n",
        "<!-- status:end -->",
        &status_markdown(),
    );
    // Every code of the table is in the generated text (the table cannot be empty or skipped).
    assert!(STATUS_TABLE.len() >= 13);
    for row in STATUS_TABLE {
        assert!(block.contains(row.c_name), "{}", row.c_name);
    }
}
