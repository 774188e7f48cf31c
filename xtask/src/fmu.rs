//! `cargo xtask fmu [--portable | --native]`: builds the FMU crate in release and packs
//! `target/fmu/SafeHri.fmu`: modelDescription.xml (generated from the Rust defaults by the
//! crate's own `safehri-fmu-md`), `binaries/<platform>/SafeHri.<ext>`, `documentation/` (the
//! variable table and the licenses) and resources/. Paths inside the archive use forward
//! slashes only.
//!
//! On linux64 the binary is portable by default: built by cargo-zigbuild for glibc 2.17
//! (`--portable`, an error when cargo-zigbuild is missing; without either flag it is used
//! when found), or with the host toolchain (`--native`), which then needs the host's glibc.

use crate::{run, workspace};
use std::fs::File;
use std::io::Write;
use std::path::PathBuf;
use std::process::Command;
use zip::write::SimpleFileOptions;
use zip::CompressionMethod;

/// The oldest glibc the portable linux64 binary runs on (the zig target's suffix).
pub const PORTABLE_GLIBC: &str = "2.17";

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

/// How the binary is built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Build {
    /// cargo-zigbuild for x86_64-unknown-linux-gnu.2.17.
    Portable,
    /// The host toolchain.
    Native,
}

fn has_zigbuild() -> bool {
    Command::new("cargo-zigbuild")
        .arg("--version")
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}

fn choose(args: &[String]) -> Result<Build, String> {
    let linux64 = cfg!(all(target_os = "linux", target_arch = "x86_64"));
    match args {
        [] if linux64 && has_zigbuild() => Ok(Build::Portable),
        [] => {
            if linux64 {
                eprintln!(
                    "xtask fmu: cargo-zigbuild not found: building with the host toolchain, so \
                     the binary needs this machine's glibc (pip install cargo-zigbuild ziglang \
                     for a portable one)"
                );
            }
            Ok(Build::Native)
        }
        [flag] if flag == "--native" => Ok(Build::Native),
        [flag] if flag == "--portable" => {
            if !linux64 {
                Err("--portable builds the linux64 binary only".into())
            } else if !has_zigbuild() {
                Err("--portable needs cargo-zigbuild and ziglang on PATH \
                     (pip install -r fmu/requirements-build.txt)"
                    .into())
            } else {
                Ok(Build::Portable)
            }
        }
        other => Err(format!(
            "unknown arguments {}: use --portable or --native",
            other.join(" ")
        )),
    }
}

/// Builds and packs the FMU; returns its path.
pub fn fmu(args: &[String]) -> Result<PathBuf, String> {
    let build = choose(args)?;
    let (root, target) = workspace()?;
    let (folder, built, packed) = platform()?;
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let release = target.join("release");
    let library_path = match build {
        Build::Native => {
            eprintln!("xtask: cargo build --release -p safehri-fmu");
            run(Command::new(&cargo).current_dir(&root).args([
                "build",
                "--release",
                "--package",
                "safehri-fmu",
            ]))?;
            release.join(built)
        }
        Build::Portable => {
            let triple = format!("x86_64-unknown-linux-gnu.{PORTABLE_GLIBC}");
            // The description tool from the same build (it runs on this host too): a host
            // build of the FMU crate in target/release would overwrite the core's library
            // files there (the core is a cdylib: no hash in their names), and every other
            // build of target/release would then rebuild the core.
            eprintln!(
                "xtask: cargo zigbuild --release -p safehri-fmu --lib --bin safehri-fmu-md \
                 --target {triple}"
            );
            run(Command::new(&cargo).current_dir(&root).args([
                "zigbuild",
                "--release",
                "--package",
                "safehri-fmu",
                "--lib",
                "--bin",
                "safehri-fmu-md",
                "--target",
                &triple,
            ]))?;
            target
                .join("x86_64-unknown-linux-gnu")
                .join("release")
                .join(built)
        }
    };
    let tools = match build {
        Build::Native => release,
        Build::Portable => target.join("x86_64-unknown-linux-gnu").join("release"),
    };
    let md_tool = tools.join(format!("safehri-fmu-md{}", std::env::consts::EXE_SUFFIX));
    let xml = run(Command::new(&md_tool).arg("xml"))?;
    let html = run(Command::new(&md_tool).arg("html"))?;
    let library = std::fs::read(&library_path)
        .map_err(|e| format!("cannot read {}: {e}", library_path.display()))?;
    let read =
        |name: &str| std::fs::read(root.join(name)).map_err(|e| format!("cannot read {name}: {e}"));
    let weights = read("assets/mlp_default.json")?;
    let license_mit = read("LICENSE-MIT")?;
    let license_apache = read("LICENSE-APACHE")?;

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
    let binary = format!("binaries/{folder}/{packed}");
    let entries: [(&str, &[u8], SimpleFileOptions); 7] = [
        ("modelDescription.xml", &xml, deflate),
        (&binary, &library, exec),
        ("documentation/index.html", &html, deflate),
        ("documentation/licenses/LICENSE-MIT", &license_mit, deflate),
        (
            "documentation/licenses/LICENSE-APACHE",
            &license_apache,
            deflate,
        ),
        ("resources/README.txt", resources_note.as_bytes(), deflate),
        ("resources/mlp_weights.json", &weights, deflate),
    ];
    for dir in [
        "binaries/",
        &format!("binaries/{folder}/"),
        "documentation/",
        "documentation/licenses/",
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
    eprintln!(
        "xtask: {} ({})",
        path.display(),
        match build {
            Build::Portable => format!("portable: glibc {PORTABLE_GLIBC} or newer"),
            Build::Native => "built with the host toolchain".to_string(),
        }
    );
    Ok(path)
}
