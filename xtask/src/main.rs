//! Build tasks of the safehri workspace:
//! - `cargo xtask fmu [--portable | --native]` builds and packs target/fmu/SafeHri.fmu
//!   (module `fmu`);
//! - `cargo xtask install --prefix DIR` installs the C library, its headers, pkg-config and
//!   CMake files under DIR (module `install`);
//! - `cargo xtask dist [--out DIR]` writes the release into dist/: the wheel, both FMUs, the C
//!   SDK tarball and SHA256SUMS (module `dist`).

mod dist;
mod fmu;
mod install;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

const USAGE: &str = "usage:
  cargo xtask fmu [--portable | --native]    build and pack target/fmu/SafeHri.fmu
  cargo xtask install --prefix DIR           install the C library, headers, pkg-config and CMake files
  cargo xtask dist [--out DIR]               the release in dist/: wheel, FMUs, C SDK tarball, SHA256SUMS";

/// Runs `cmd`; its stdout, or an error naming the program (its stderr is passed on).
pub(crate) fn run(cmd: &mut Command) -> Result<Vec<u8>, String> {
    let program = cmd.get_program().to_string_lossy().into_owned();
    let out = cmd
        .stderr(std::process::Stdio::inherit())
        .output()
        .map_err(|e| format!("cannot run {program}: {e}"))?;
    if !out.status.success() {
        return Err(format!("{program} failed with {}", out.status));
    }
    Ok(out.stdout)
}

/// The workspace root and its target directory.
pub(crate) fn workspace() -> Result<(PathBuf, PathBuf), String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .ok_or("xtask has no parent directory")?
        .to_path_buf();
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .map(|p| if p.is_absolute() { p } else { root.join(p) })
        .unwrap_or_else(|| root.join("target"));
    Ok((root, target))
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("fmu") => fmu::fmu(&args[1..]).map(|p| p.display().to_string()),
        Some("install") => install::install(&args[1..]).map(|p| p.display().to_string()),
        Some("dist") => dist::dist(&args[1..]).map(|p| p.display().to_string()),
        _ => {
            eprintln!("{USAGE}");
            return ExitCode::from(2);
        }
    };
    match result {
        Ok(line) => {
            println!("{line}");
            std::io::stdout().flush().ok();
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("xtask {}: {e}", args[0]);
            ExitCode::FAILURE
        }
    }
}
