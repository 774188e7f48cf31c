//! `cargo xtask fmu`: builds the FMU crate in release and packs `target/fmu/SafeHri.fmu`:
//! modelDescription.xml (generated from the Rust defaults by the crate's own
//! `safehri-fmu-md`), binaries/<platform>/SafeHri.<ext>, documentation/index.html and
//! resources/. Paths inside the archive use forward slashes only.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use zip::write::SimpleFileOptions;
use zip::CompressionMethod;

const USAGE: &str = "usage: cargo xtask fmu    build and pack target/fmu/SafeHri.fmu";

/// (FMI platform folder, library file the build makes, library file name inside the FMU).
fn platform() -> Result<(&'static str, &'static str, &'static str), String> {
    if cfg!(all(target_os = "linux", target_arch = "x86_64")) {
        Ok(("linux64", "libsafehri_fmu.so", "SafeHri.so"))
    } else if cfg!(all(target_os = "macos", target_arch = "x86_64")) {
        Ok(("darwin64", "libsafehri_fmu.dylib", "SafeHri.dylib"))
    } else if cfg!(all(target_os = "windows", target_arch = "x86_64")) {
        Ok(("win64", "safehri_fmu.dll", "SafeHri.dll"))
    } else {
        Err("no FMI 2.0 platform name for this host (linux64, darwin64, win64 are known)".into())
    }
}

fn run(cmd: &mut Command) -> Result<Vec<u8>, String> {
    let out = cmd
        .output()
        .map_err(|e| format!("cannot run {cmd:?}: {e}"))?;
    if !out.status.success() {
        std::io::stderr().write_all(&out.stderr).ok();
        return Err(format!("{cmd:?} failed with {}", out.status));
    }
    Ok(out.stdout)
}

fn fmu() -> Result<PathBuf, String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .ok_or("xtask has no parent directory")?
        .to_path_buf();
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .map(|p| if p.is_absolute() { p } else { root.join(p) })
        .unwrap_or_else(|| root.join("target"));
    let (folder, built, packed) = platform()?;
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    eprintln!("xtask: cargo build --release -p safehri-fmu");
    let status = Command::new(&cargo)
        .current_dir(&root)
        .args(["build", "--release", "--package", "safehri-fmu"])
        .status()
        .map_err(|e| format!("cannot run cargo: {e}"))?;
    if !status.success() {
        return Err(format!("cargo build failed with {status}"));
    }
    let release = target.join("release");
    let md_tool = release.join(format!("safehri-fmu-md{}", std::env::consts::EXE_SUFFIX));
    let xml = run(Command::new(&md_tool).arg("xml"))?;
    let html = run(Command::new(&md_tool).arg("html"))?;
    let library = std::fs::read(release.join(built))
        .map_err(|e| format!("cannot read {}: {e}", release.join(built).display()))?;

    let out_dir = target.join("fmu");
    std::fs::create_dir_all(&out_dir).map_err(|e| e.to_string())?;
    let path = out_dir.join("SafeHri.fmu");
    let tmp = out_dir.join("SafeHri.fmu.part");
    let file = File::create(&tmp).map_err(|e| format!("cannot create {}: {e}", tmp.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let deflate = SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        .unix_permissions(0o644);
    let exec = deflate.unix_permissions(0o755);
    let z = |e: zip::result::ZipError| format!("zip: {e}");
    let resources_note = "SafeHri.fmu resources: mlp_weights.json holds the neural-network human \
                          model (human_model = 1), as made by `safehri train-mlp`. Replace it to \
                          use other weights; without it the FMU uses the same built-in weights.\n";
    let weights_path = root.join("assets").join("mlp_default.json");
    let weights = std::fs::read(&weights_path)
        .map_err(|e| format!("cannot read {}: {e}", weights_path.display()))?;
    let binary = format!("binaries/{folder}/{packed}");
    let entries: [(&str, &[u8], SimpleFileOptions); 5] = [
        ("modelDescription.xml", &xml, deflate),
        (&binary, &library, exec),
        ("documentation/index.html", &html, deflate),
        ("resources/README.txt", resources_note.as_bytes(), deflate),
        ("resources/mlp_weights.json", &weights, deflate),
    ];
    for dir in [
        "binaries/",
        &format!("binaries/{folder}/"),
        "documentation/",
        "resources/",
    ] {
        zip.add_directory(dir, exec).map_err(z)?;
    }
    for (name, bytes, options) in entries {
        debug_assert!(!name.contains('\\'));
        zip.start_file(name, options).map_err(z)?;
        zip.write_all(bytes).map_err(|e| e.to_string())?;
    }
    zip.finish().map_err(z)?;
    std::fs::rename(&tmp, &path).map_err(|e| e.to_string())?;
    std::fs::write(out_dir.join("modelDescription.xml"), &xml).map_err(|e| e.to_string())?;
    Ok(path)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("fmu") => match fmu() {
            Ok(p) => {
                println!("{}", p.display());
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("xtask fmu: {e}");
                ExitCode::FAILURE
            }
        },
        _ => {
            eprintln!("{USAGE}");
            ExitCode::from(2)
        }
    }
}
