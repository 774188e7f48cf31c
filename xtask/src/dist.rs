//! `cargo xtask dist [--out DIR]`: what a user installs without a Rust toolchain, in DIR
//! (default dist/):
//! - `safehri-VERSION-cpXY-cpXY-manylinux_2_17_x86_64.manylinux2014_x86_64.whl`: the Python
//!   package, its native module built by maturin and linked by zig for glibc 2.17 (in the
//!   FMUs' portable build, see `fmu::portable_build`), and both FMUs;
//! - `SafeHri.fmu` and `SafeHri3.fmu` (the portable builds of `cargo xtask fmu --portable`);
//! - `safehri-VERSION-x86_64-linux-gnu.tar.gz`: the C SDK, the layout of `cargo xtask install`
//!   (lib/, include/, lib/pkgconfig, lib/cmake, share/licenses) with a relocatable pkg-config
//!   file (`${pcfiledir}`), so it works wherever it is unpacked;
//! - `SHA256SUMS` of the four, in the format `sha256sum -c` reads.
//!
//! Reproducible: every timestamp is `SOURCE_DATE_EPOCH` (default: the last commit's time), the
//! tarball's entries are sorted with owner 0, and the same inputs give the same SHA256SUMS.
//! The wheel is built by maturin (found on PATH, or `MATURIN`) for the Python interpreter
//! `PYTHON` (default: `python3` on PATH).

use crate::{fmu, install, run, workspace};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::process::Command;

const VERSION: &str = env!("CARGO_PKG_VERSION");
/// The glibc the wheel's native module needs at most (manylinux2014).
const MANYLINUX: &str = "manylinux2014";

fn parse(args: &[String], root: &Path) -> Result<PathBuf, String> {
    match args {
        [] => Ok(root.join("dist")),
        [flag, dir] if flag == "--out" => Ok(PathBuf::from(dir)),
        _ => Err("usage: cargo xtask dist [--out DIR]".into()),
    }
}

/// SOURCE_DATE_EPOCH, or the last commit's time when it is unset (then set for the builds
/// this task starts: the FMUs' generationDateAndTime and the wheel's zip entries).
fn source_date_epoch(root: &Path) -> Result<u64, String> {
    if let Ok(s) = std::env::var("SOURCE_DATE_EPOCH") {
        return s
            .trim()
            .parse()
            .map_err(|_| format!("SOURCE_DATE_EPOCH is not a number of seconds: {s:?}"));
    }
    let out = run(Command::new("git")
        .current_dir(root)
        .args(["log", "-1", "--format=%ct"]))?;
    let text = String::from_utf8_lossy(&out);
    text.trim()
        .parse()
        .map_err(|_| format!("git log gave no commit time: {text:?}"))
}

fn program(env: &str, default: &str) -> std::ffi::OsString {
    std::env::var_os(env).unwrap_or_else(|| default.into())
}

/// Builds everything into `out`; returns it.
pub fn dist(args: &[String]) -> Result<PathBuf, String> {
    if !cfg!(target_os = "linux") {
        return Err("dist supports Linux only".into());
    }
    let (root, target) = workspace()?;
    let out = parse(args, &root)?;
    let out = std::path::absolute(&out).map_err(|e| e.to_string())?;
    let epoch = source_date_epoch(&root)?;
    // For the builds this task starts (they inherit it); xtask runs no other thread.
    std::env::set_var("SOURCE_DATE_EPOCH", epoch.to_string());
    if out.exists() {
        std::fs::remove_dir_all(&out)
            .map_err(|e| format!("cannot clear {}: {e}", out.display()))?;
    }
    std::fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;

    // The FMUs, portable.
    fmu::fmu(&["--portable".to_string()])?;
    let fmus = ["SafeHri.fmu", "SafeHri3.fmu"];
    for name in fmus {
        copy(&target.join("fmu").join(name), &out.join(name))?;
    }

    // The C SDK: `cargo xtask install` into a staging prefix, packed relocatable.
    let stage = target.join("dist-stage");
    if stage.exists() {
        std::fs::remove_dir_all(&stage).map_err(|e| e.to_string())?;
    }
    let sdk_name = format!("safehri-{VERSION}-x86_64-linux-gnu");
    let prefix = stage.join(&sdk_name);
    install::install(&["--prefix".to_string(), prefix.display().to_string()])?;
    std::fs::write(
        prefix.join("lib/pkgconfig/safehri.pc"),
        install::pkg_config("${pcfiledir}/../.."),
    )
    .map_err(|e| e.to_string())?;
    let sdk = out.join(format!("{sdk_name}.tar.gz"));
    write_tarball(&stage, &sdk_name, &sdk, epoch)?;

    // The wheel: the FMUs as package data, the native module for glibc 2.17.
    let package = root.join("python").join("safehri");
    for name in fmus {
        copy(&target.join("fmu").join(name), &package.join(name))?;
    }
    let python = fmu::WheelPython::find()?.executable;
    let mut maturin = Command::new(program("MATURIN", "maturin"));
    maturin
        .current_dir(root.join("python"))
        // The portable build's folder, target and linker (zig through cargo-zigbuild for glibc
        // 2.17, see fmu::portable_build): the FMU build above has built every unit but the
        // Python glue, with the features this build gives them, so none is compiled again.
        // (Not maturin's --zig: its wrapper is another linker, and the linker is part of
        // cargo's fingerprint of every unit.) maturin still checks the glibc symbol versions
        // against manylinux2014.
        .env("CARGO_TARGET_DIR", fmu::portable_dir(&target))
        .env(fmu::PORTABLE_LINKER_ENV, fmu::portable_linker(&target)?)
        .args(["build", "--release", "--target", fmu::PORTABLE_TARGET])
        .args(["--compatibility", MANYLINUX])
        .arg("--interpreter")
        .arg(&python)
        .arg("--out")
        .arg(&out);
    eprintln!("xtask: {maturin:?}");
    run(&mut maturin).map_err(|e| {
        format!("{e} (maturin and zig: pip install maturin ziglang; scripts/test.sh installs them into .venv)")
    })?;

    // SHA256SUMS of everything in `out`, sorted by name.
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .map_err(|e| e.to_string())?
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let mut sums = String::new();
    for name in &names {
        let bytes = std::fs::read(out.join(name)).map_err(|e| e.to_string())?;
        sums += &format!("{:x}  {name}\n", Sha256::digest(&bytes));
    }
    std::fs::write(out.join("SHA256SUMS"), sums).map_err(|e| e.to_string())?;
    std::fs::remove_dir_all(&stage).map_err(|e| e.to_string())?;
    eprintln!(
        "xtask: {} ({} files, SOURCE_DATE_EPOCH={epoch})",
        out.display(),
        names.len()
    );
    Ok(out)
}

fn copy(from: &Path, to: &Path) -> Result<(), String> {
    std::fs::copy(from, to)
        .map(|_| ())
        .map_err(|e| format!("cannot copy {} to {}: {e}", from.display(), to.display()))
}

/// `dir/top` as a gzip'd tarball at `path`: entries sorted by path, owner 0:0, modes from
/// the files (0755 or 0644), symlinks kept, every mtime `epoch`, no gzip timestamp.
fn write_tarball(dir: &Path, top: &str, path: &Path, epoch: u64) -> Result<(), String> {
    let mut entries = Vec::new();
    collect(&dir.join(top), Path::new(top), &mut entries)?;
    entries.sort();
    let file = std::fs::File::create(path)
        .map_err(|e| format!("cannot create {}: {e}", path.display()))?;
    let gz = flate2::GzBuilder::new()
        .mtime(0)
        .write(file, flate2::Compression::default());
    let mut tar = tar::Builder::new(gz);
    tar.mode(tar::HeaderMode::Deterministic);
    let io = |e: std::io::Error| format!("tar {}: {e}", path.display());
    for relative in entries {
        let full = dir.join(&relative);
        let meta = std::fs::symlink_metadata(&full).map_err(io)?;
        let mut header = tar::Header::new_gnu();
        header.set_mtime(epoch);
        header.set_uid(0);
        header.set_gid(0);
        if meta.file_type().is_symlink() {
            let link = std::fs::read_link(&full).map_err(io)?;
            header.set_entry_type(tar::EntryType::Symlink);
            header.set_mode(0o777);
            header.set_size(0);
            tar.append_link(&mut header, &relative, &link).map_err(io)?;
        } else if meta.is_dir() {
            header.set_entry_type(tar::EntryType::Directory);
            header.set_mode(0o755);
            header.set_size(0);
            tar.append_data(&mut header, &relative, std::io::empty())
                .map_err(io)?;
        } else {
            use std::os::unix::fs::PermissionsExt;
            let executable = meta.permissions().mode() & 0o111 != 0;
            header.set_entry_type(tar::EntryType::Regular);
            header.set_mode(if executable { 0o755 } else { 0o644 });
            header.set_size(meta.len());
            let data = std::fs::File::open(&full).map_err(io)?;
            tar.append_data(&mut header, &relative, data).map_err(io)?;
        }
    }
    tar.into_inner().map_err(io)?.finish().map_err(io)?;
    Ok(())
}

/// Every path under `full` (itself included), relative to the tarball's root.
fn collect(full: &Path, relative: &Path, out: &mut Vec<PathBuf>) -> Result<(), String> {
    out.push(relative.to_path_buf());
    let meta = std::fs::symlink_metadata(full).map_err(|e| e.to_string())?;
    if meta.is_dir() {
        for entry in std::fs::read_dir(full).map_err(|e| e.to_string())? {
            let entry = entry.map_err(|e| e.to_string())?;
            collect(&entry.path(), &relative.join(entry.file_name()), out)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tarball_is_the_same_bytes_for_the_same_tree_whatever_the_file_times() {
        let base = std::env::temp_dir().join(format!("safehri-dist-test-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        let top = base.join("sdk");
        std::fs::create_dir_all(top.join("lib")).unwrap();
        std::fs::write(top.join("lib/libx.so.1"), b"library").unwrap();
        std::fs::write(top.join("README"), b"read me").unwrap();
        std::os::unix::fs::symlink("libx.so.1", top.join("lib/libx.so")).unwrap();
        let (a, b) = (base.join("a.tar.gz"), base.join("b.tar.gz"));
        write_tarball(&base, "sdk", &a, 1_700_000_000).unwrap();
        // Touch a file: its mtime changes, the tarball does not.
        std::fs::write(top.join("README"), b"read me").unwrap();
        write_tarball(&base, "sdk", &b, 1_700_000_000).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
        // Another epoch is another tarball: the times are in it.
        write_tarball(&base, "sdk", &b, 1_700_000_001).unwrap();
        assert_ne!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
        // Sorted entries, the symlink kept as a link, owner 0.
        let gz = flate2::read::GzDecoder::new(std::fs::File::open(&a).unwrap());
        let mut archive = tar::Archive::new(gz);
        let mut seen = Vec::new();
        for entry in archive.entries().unwrap() {
            let entry = entry.unwrap();
            let h = entry.header();
            assert_eq!(
                (h.uid().unwrap(), h.gid().unwrap(), h.mtime().unwrap()),
                (0, 0, 1_700_000_000)
            );
            let path = entry.path().unwrap().display().to_string();
            if path == "sdk/lib/libx.so" {
                assert_eq!(h.entry_type(), tar::EntryType::Symlink);
                assert_eq!(
                    entry.link_name().unwrap().unwrap().display().to_string(),
                    "libx.so.1"
                );
            }
            seen.push(path);
        }
        let mut sorted = seen.clone();
        sorted.sort();
        assert_eq!(seen, sorted);
        assert_eq!(seen.len(), 5, "{seen:?}");
        std::fs::remove_dir_all(&base).unwrap();
    }
}
