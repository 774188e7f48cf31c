//! Prints the generated modelDescription.xml (`xml`, the default), documentation/index.html
//! (`html`) or the GUID (`guid`) of this build; `cargo xtask fmu` packs them.

fn main() {
    let what = std::env::args().nth(1).unwrap_or_else(|| "xml".into());
    match what.as_str() {
        "xml" => print!("{}", safehri_fmu::model_description_xml()),
        "html" => print!("{}", safehri_fmu::documentation_html()),
        "guid" => println!("{}", safehri_fmu::guid()),
        other => {
            eprintln!("usage: safehri-fmu-md [xml|html|guid] (got {other:?})");
            std::process::exit(2);
        }
    }
}
