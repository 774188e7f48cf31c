//! Prints what the FMU's archive and docs are generated from: modelDescription.xml (`xml`, the
//! default; generationDateAndTime from SOURCE_DATE_EPOCH or now), documentation/index.html
//! (`html`), the Markdown variable table of docs/fmu.md (`md`) or the GUID (`guid`) of this
//! build. `cargo xtask fmu` packs the first two.

fn main() {
    let what = std::env::args().nth(1).unwrap_or_else(|| "xml".into());
    match what.as_str() {
        "xml" => print!(
            "{}",
            safehri_fmi2::model_description_xml(
                &safehri_fmu::description::generation_date_and_time()
            )
        ),
        "html" => print!("{}", safehri_fmi2::documentation_html()),
        "md" => print!("{}", safehri_fmi2::documentation::variables_markdown()),
        "guid" => println!("{}", safehri_fmi2::guid()),
        other => {
            eprintln!("usage: safehri-fmi2-md [xml|html|md|guid] (got \"{other}\")");
            std::process::exit(2);
        }
    }
}
