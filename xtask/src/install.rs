//! `cargo xtask install --prefix DIR`: builds the C library in release and installs, under
//! DIR: include/safehri.h and safehri.hpp; lib/libsafehri.so.X.Y.Z with the symlinks
//! libsafehri.so.0 (its SONAME) and libsafehri.so; lib/libsafehri.a; lib/pkgconfig/safehri.pc;
//! lib/cmake/safehri/safehriConfig.cmake and safehriConfigVersion.cmake (imported targets
//! safehri::safehri and safehri::safehri_static); share/licenses/safehri/. Linux only.

use crate::{run, workspace};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The package version: the core crate's (xtask keeps the same version; a test checks it).
const VERSION: &str = env!("CARGO_PKG_VERSION");
/// The SONAME the library is linked with (build.rs of the safehri package).
const SONAME: &str = "libsafehri.so.0";
/// The system libraries a program linking libsafehri.a also needs (rustc's
/// `--print native-static-libs` for x86_64-unknown-linux-gnu; the install test links the static
/// library with exactly these).
const STATIC_LIBS: [&str; 7] = ["gcc_s", "util", "rt", "pthread", "m", "dl", "c"];

fn parse(args: &[String]) -> Result<PathBuf, String> {
    match args {
        [flag, dir] if flag == "--prefix" => Ok(PathBuf::from(dir)),
        [arg] if arg.starts_with("--prefix=") => Ok(PathBuf::from(&arg["--prefix=".len()..])),
        _ => Err("usage: cargo xtask install --prefix DIR".into()),
    }
}

fn write(path: &Path, text: impl AsRef<[u8]>) -> Result<(), String> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

fn copy(from: &Path, to: &Path) -> Result<(), String> {
    let bytes = std::fs::read(from).map_err(|e| format!("cannot read {}: {e}", from.display()))?;
    // Replace, never write through: the old file may be in use or a symlink.
    let _ = std::fs::remove_file(to);
    write(to, bytes)
}

#[cfg(unix)]
fn symlink(target: &str, link: &Path) -> Result<(), String> {
    let _ = std::fs::remove_file(link);
    std::os::unix::fs::symlink(target, link)
        .map_err(|e| format!("cannot link {} -> {target}: {e}", link.display()))
}

#[cfg(not(unix))]
fn symlink(_: &str, _: &Path) -> Result<(), String> {
    Err("install supports Linux only".into())
}

/// safehri.pc with `prefix` (a path, or `${pcfiledir}/../..` for a relocatable file).
pub fn pkg_config(prefix: &str) -> String {
    let private: Vec<String> = STATIC_LIBS.iter().map(|l| format!("-l{l}")).collect();
    format!(
        "# pkg-config file of safehri's C library (installed by cargo xtask install).\n\
         prefix={prefix}\n\
         exec_prefix=${{prefix}}\n\
         libdir=${{exec_prefix}}/lib\n\
         includedir=${{prefix}}/include\n\
         \n\
         Name: safehri\n\
         Description: Safe exploration of human models during human-robot interaction (C ABI)\n\
         Version: {VERSION}\n\
         Libs: -L${{libdir}} -lsafehri\n\
         Libs.private: {}\n\
         Cflags: -I${{includedir}}\n",
        private.join(" ")
    )
}

/// safehriConfig.cmake: relocatable (paths relative to the file's own directory).
pub fn cmake_config(library: &str) -> String {
    format!(
        r#"# CMake package configuration of safehri's C library (installed by cargo xtask install).
# find_package(safehri CONFIG) defines the imported targets
#   safehri::safehri         the shared library ({SONAME}), with include/ as its include directory
#   safehri::safehri_static  the static library, with the system libraries it needs
# and safehri_INCLUDE_DIRS, safehri_LIBRARIES.
get_filename_component(_safehri_prefix "${{CMAKE_CURRENT_LIST_DIR}}/../../.." ABSOLUTE)
if(NOT TARGET safehri::safehri)
  add_library(safehri::safehri SHARED IMPORTED)
  set_target_properties(safehri::safehri PROPERTIES
    IMPORTED_LOCATION "${{_safehri_prefix}}/lib/{library}"
    IMPORTED_SONAME "{SONAME}"
    INTERFACE_INCLUDE_DIRECTORIES "${{_safehri_prefix}}/include")
endif()
if(NOT TARGET safehri::safehri_static)
  add_library(safehri::safehri_static STATIC IMPORTED)
  set_target_properties(safehri::safehri_static PROPERTIES
    IMPORTED_LOCATION "${{_safehri_prefix}}/lib/libsafehri.a"
    INTERFACE_INCLUDE_DIRECTORIES "${{_safehri_prefix}}/include"
    INTERFACE_LINK_LIBRARIES "{}")
endif()
set(safehri_INCLUDE_DIRS "${{_safehri_prefix}}/include")
set(safehri_LIBRARIES safehri::safehri)
unset(_safehri_prefix)
"#,
        STATIC_LIBS.join(";")
    )
}

/// safehriConfigVersion.cmake: the ABI changes additively only, so this version satisfies a
/// request for itself or any older version; 64-bit only.
pub fn cmake_config_version() -> String {
    format!(
        r#"# Version file of safehri's CMake package (installed by cargo xtask install). The C ABI
# changes additively only, so any newer version satisfies a request for an older one.
set(PACKAGE_VERSION "{VERSION}")
if(PACKAGE_FIND_VERSION VERSION_GREATER PACKAGE_VERSION)
  set(PACKAGE_VERSION_COMPATIBLE FALSE)
else()
  set(PACKAGE_VERSION_COMPATIBLE TRUE)
  if(PACKAGE_FIND_VERSION VERSION_EQUAL PACKAGE_VERSION)
    set(PACKAGE_VERSION_EXACT TRUE)
  endif()
endif()
if(NOT "${{CMAKE_SIZEOF_VOID_P}}" STREQUAL "" AND NOT "${{CMAKE_SIZEOF_VOID_P}}" STREQUAL "8")
  set(PACKAGE_VERSION "${{PACKAGE_VERSION}} (64-bit)")
  set(PACKAGE_VERSION_UNSUITABLE TRUE)
endif()
"#
    )
}

/// Builds and installs; returns the prefix.
pub fn install(args: &[String]) -> Result<PathBuf, String> {
    if !cfg!(target_os = "linux") {
        return Err("install supports Linux only".into());
    }
    let prefix = parse(args)?;
    let prefix = std::path::absolute(&prefix).map_err(|e| e.to_string())?;
    let (root, target) = workspace()?;
    // A target directory of its own: the core is a cdylib, so its library files carry no
    // hash, and this build (other features) would overwrite the ones every other build of
    // target/release links, which then all rebuild the core.
    let target = target.join("capi");
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    // The C ABI alone: no lab, no command line, no reference QP (what a simulator links).
    eprintln!(
        "xtask: cargo build --release --lib -p safehri --no-default-features --features capi \
         (target directory {})",
        target.display()
    );
    run(Command::new(&cargo)
        .current_dir(&root)
        .env("CARGO_TARGET_DIR", &target)
        .args([
            "build",
            "--release",
            "--lib",
            "--package",
            "safehri",
            "--no-default-features",
            "--features",
            "capi",
        ]))?;
    let release = target.join("release");
    let lib = prefix.join("lib");
    let library = format!("libsafehri.so.{VERSION}");
    copy(&release.join("libsafehri.so"), &lib.join(&library))?;
    symlink(&library, &lib.join(SONAME))?;
    symlink(SONAME, &lib.join("libsafehri.so"))?;
    copy(&release.join("libsafehri.a"), &lib.join("libsafehri.a"))?;
    for header in ["safehri.h", "safehri.hpp"] {
        copy(
            &root.join("include").join(header),
            &prefix.join("include").join(header),
        )?;
    }
    write(
        &lib.join("pkgconfig").join("safehri.pc"),
        pkg_config(&prefix.display().to_string()),
    )?;
    let cmake = lib.join("cmake").join("safehri");
    write(&cmake.join("safehriConfig.cmake"), cmake_config(&library))?;
    write(
        &cmake.join("safehriConfigVersion.cmake"),
        cmake_config_version(),
    )?;
    for license in ["LICENSE-MIT", "LICENSE-APACHE"] {
        copy(
            &root.join(license),
            &prefix.join("share/licenses/safehri").join(license),
        )?;
    }
    eprintln!(
        "xtask: installed safehri {VERSION} under {}",
        prefix.display()
    );
    Ok(prefix)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_installed_version_is_the_core_crates() {
        let manifest =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../Cargo.toml")).unwrap();
        let package = &manifest[manifest.find("[package]").unwrap()..];
        assert!(
            package.contains(&format!("\nversion = \"{VERSION}\"\n")),
            "xtask's version {VERSION} differs from the safehri package's"
        );
    }

    #[test]
    fn prefix_argument_forms() {
        let a = |v: &[&str]| parse(&v.iter().map(|s| s.to_string()).collect::<Vec<_>>());
        assert_eq!(a(&["--prefix", "/opt/x"]).unwrap(), PathBuf::from("/opt/x"));
        assert_eq!(a(&["--prefix=/opt/y"]).unwrap(), PathBuf::from("/opt/y"));
        assert!(a(&[]).is_err() && a(&["/opt/x"]).is_err());
    }

    #[test]
    fn pkg_config_and_cmake_files_name_the_installed_files() {
        let pc = pkg_config("/opt/safehri");
        assert!(pc.contains("prefix=/opt/safehri\n"));
        assert!(pc.contains(&format!("Version: {VERSION}\n")));
        assert!(pc.contains("Libs: -L${libdir} -lsafehri\n"));
        assert!(pc.contains("Libs.private: -lgcc_s -lutil -lrt -lpthread -lm -ldl -lc\n"));
        let cfg = cmake_config("libsafehri.so.0.2.0");
        assert!(cfg.contains("IMPORTED_LOCATION \"${_safehri_prefix}/lib/libsafehri.so.0.2.0\""));
        assert!(cfg.contains("IMPORTED_SONAME \"libsafehri.so.0\""));
        assert!(cmake_config_version().contains(&format!("set(PACKAGE_VERSION \"{VERSION}\")")));
    }
}
