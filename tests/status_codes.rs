//! docs/robustness.md lists the status codes exactly as the one table (`status_table!`,
//! src/error.rs) defines them. `SAFEHRI_BLESS=1 cargo test --release --test status_codes`
//! rewrites its table.

use safehri::error::STATUS_TABLE;

const BEGIN: &str = "<!-- status:begin (generated from src/error.rs) -->\n";
const END: &str = "<!-- status:end -->";

/// The table as markdown: one row per code, in code order.
fn markdown() -> String {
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
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/robustness.md");
    let doc = std::fs::read_to_string(path).expect("docs/robustness.md");
    let start = doc.find(BEGIN).expect("begin marker") + BEGIN.len();
    let end = doc[start..].find(END).expect("end marker") + start;
    let fresh = markdown();
    if std::env::var_os("SAFEHRI_BLESS").is_some() {
        let updated = format!("{}{fresh}{}", &doc[..start], &doc[end..]);
        std::fs::write(path, updated).unwrap();
        return;
    }
    assert_eq!(
        &doc[start..end],
        fresh,
        "docs/robustness.md is stale: SAFEHRI_BLESS=1 cargo test --release --test status_codes"
    );
    // Every code of the table is in the generated text (the table cannot be empty or skipped).
    assert!(STATUS_TABLE.len() >= 13);
    for row in STATUS_TABLE {
        assert!(doc[start..end].contains(row.c_name), "{}", row.c_name);
    }
}
