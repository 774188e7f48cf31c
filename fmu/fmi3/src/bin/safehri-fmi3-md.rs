//! Prints what SafeHri3.fmu's archive and docs are generated from: modelDescription.xml
//! (`xml`, the default; generationDateAndTime from SOURCE_DATE_EPOCH or now), the Markdown
//! variable table of docs/fmu.md (`md`) or the instantiationToken (`token`) of this build.
//! `cargo xtask fmu` packs the first.

fn main() {
    let what = std::env::args().nth(1).unwrap_or_else(|| "xml".into());
    match what.as_str() {
        "xml" => print!(
            "{}",
            safehri_fmi3::model_description::model_description_xml(
                &safehri_fmu::description::generation_date_and_time()
            )
        ),
        "md" => print!("{}", safehri_fmi3::documentation::variables_markdown()),
        "token" => println!("{}", safehri_fmi3::model_description::instantiation_token()),
        other => {
            eprintln!("usage: safehri-fmi3-md [xml|md|token] (got \"{other}\")");
            std::process::exit(2);
        }
    }
}
