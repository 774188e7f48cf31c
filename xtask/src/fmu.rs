//! `cargo xtask fmu [--portable | --native]`: builds the two FMU glue crates in release and
//! packs `target/fmu/SafeHri.fmu` (FMI 2.0, `safehri-fmi2`) and `target/fmu/SafeHri3.fmu`
//! (FMI 3.0, `safehri-fmi3`): modelDescription.xml (generated from the Rust defaults by each
//! crate's own `safehri-fmi{2,3}-md`), `binaries/<platform>/<modelIdentifier>.<ext>`,
//! `documentation/` (the variable table and the licenses) and resources/. Paths inside the
//! archives use forward slashes only.
//!
//! On linux64 the binary is portable by default: linked by zig (through cargo-zigbuild) for
//! glibc 2.17 (`--portable`, an error when cargo-zigbuild is missing; without either flag it
//! is used when found), or with the host toolchain (`--native`), which then needs the host's
//! glibc.
//!
//! The portable build is the release's one build of native code: both FMUs and the wheel's
//! module `safehri._native` (package `safehri-python`) in one cargo invocation, so that
//! `cargo xtask dist`'s maturin finds every unit built (see [`portable_build`]).

use crate::{run, workspace};
use std::fs::File;
use std::io::Write;
use std::path::PathBuf;
use std::process::Command;
use zip::write::SimpleFileOptions;
use zip::CompressionMethod;

/// The oldest glibc the portable linux64 binary runs on (the zig target's suffix).
pub const PORTABLE_GLIBC: &str = "2.17";

/// One FMU to pack: its standard's names for the platform and the files.
struct Standard {
    /// The glue crate.
    package: &'static str,
    /// Its model-description tool.
    md_tool: &'static str,
    /// The modelIdentifier (the archive's and the binary's name).
    identifier: &'static str,
    /// FMI platform folders (linux, macOS, Windows on x86_64).
    folders: [&'static str; 3],
    /// The library's base name as cargo writes it.
    library: &'static str,
}

const STANDARDS: [Standard; 2] = [
    Standard {
        package: "safehri-fmi2",
        md_tool: "safehri-fmi2-md",
        identifier: "SafeHri",
        folders: ["linux64", "darwin64", "win64"],
        library: "safehri_fmi2",
    },
    Standard {
        package: "safehri-fmi3",
        md_tool: "safehri-fmi3-md",
        identifier: "SafeHri3",
        folders: ["x86_64-linux", "x86_64-darwin", "x86_64-windows"],
        library: "safehri_fmi3",
    },
];

/// (FMI platform folder, library file the build makes, library file name inside the FMU).
fn platform(s: &Standard) -> Result<(&'static str, String, String), String> {
    let id = s.identifier;
    let lib = s.library;
    if cfg!(all(target_os = "linux", target_arch = "x86_64")) {
        Ok((s.folders[0], format!("lib{lib}.so"), format!("{id}.so")))
    } else if cfg!(all(target_os = "macos", target_arch = "x86_64")) {
        Ok((
            s.folders[1],
            format!("lib{lib}.dylib"),
            format!("{id}.dylib"),
        ))
    } else if cfg!(all(target_os = "windows", target_arch = "x86_64")) {
        Ok((s.folders[2], format!("{lib}.dll"), format!("{id}.dll")))
    } else {
        Err("no FMI platform name for this host (x86_64 Linux, macOS, Windows are known)".into())
    }
}

/// How the binary is built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Build {
    /// zig (through cargo-zigbuild) for glibc 2.17: [`portable_build`].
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

/// Builds and packs both FMUs; returns the FMI 2.0 one's path.
pub fn fmu(args: &[String]) -> Result<PathBuf, String> {
    let build = choose(args)?;
    let (root, target) = workspace()?;
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    // Both glue crates and their description tools in one build (the tools run on this host
    // too). The portable build goes to its own target folder: a host build of the FMU crates
    // in target/release would overwrite the core's library files there (the core is a
    // cdylib: no hash in their names), and every other build of target/release would then
    // rebuild the core.
    let mut command = Command::new(&cargo);
    command.current_dir(&root).args(["build", "--release"]);
    for s in &STANDARDS {
        command.args(["--package", s.package, "--bin", s.md_tool]);
    }
    if build == Build::Portable {
        portable_build(&mut command, &target)?;
    }
    command.arg("--lib");
    eprintln!("xtask: {command:?}");
    run(&mut command)?;
    let tools = match build {
        Build::Native => target.join("release"),
        Build::Portable => portable_dir(&target).join(PORTABLE_TARGET).join("release"),
    };
    let mut first = None;
    for s in &STANDARDS {
        let path = pack(s, &root, &target, &tools, build)?;
        first.get_or_insert(path);
    }
    Ok(first.expect("two standards"))
}

/// The rustc target of the portable builds (the glibc version is the linker's business).
pub const PORTABLE_TARGET: &str = "x86_64-unknown-linux-gnu";

/// The environment variable that names the linker of [`PORTABLE_TARGET`] for cargo.
pub const PORTABLE_LINKER_ENV: &str = "CARGO_TARGET_X86_64_UNKNOWN_LINUX_GNU_LINKER";

/// The portable builds' target folder, `target/portable`.
pub fn portable_dir(target: &std::path::Path) -> PathBuf {
    target.join("portable")
}

/// Turns `command` (a `cargo build --release` of the FMU crates) into the portable build:
/// target [`PORTABLE_TARGET`] in [`portable_dir`], linked by [`portable_linker`], and the
/// wheel's module `safehri-python` selected too; `cargo xtask dist`'s maturin builds in the
/// same folder with the same linker and environment.
///
/// Why one build for both, and why this linker: cargo's fingerprint of every unit holds the
/// linker's path, and `cargo zigbuild` and `maturin --zig` each write a wrapper of their own
/// (another file for each executable), so two zig builds in one folder rebuilt each other's
/// units. And the core is a cdylib too, so its rlib has no hash in its file name: a build
/// that gives it other features overwrites it. So both builds link through the one wrapper
/// below, and the FMU build selects the Python module, which makes the features of every
/// shared package (the core included) those of the wheel's own build: maturin then compiles
/// only the Python glue. The folder is its own because this linker also links the build
/// scripts and proc macros (target = host, and cargo applies a target's linker to the host
/// then): in target/ they would be rebuilt by every host build and back (cargo-zigbuild
/// avoids that with an unstable cargo setting forced on through a channel override; not
/// this build).
fn portable_build(command: &mut Command, target: &std::path::Path) -> Result<(), String> {
    let linker = portable_linker(target)?;
    let python = WheelPython::find()?;
    command
        .args(["--target", PORTABLE_TARGET, "--package", "safehri-python"])
        .env("CARGO_TARGET_DIR", portable_dir(target))
        .env(PORTABLE_LINKER_ENV, linker)
        // What maturin 1.16 (fmu/requirements-build.txt) tells pyo3's build script, whose
        // output depends on these variables: the same values, or maturin's build recompiles
        // the pyo3 crates and this one then again.
        .env("PYO3_PYTHON", &python.executable)
        .env("PYO3_ENVIRONMENT_SIGNATURE", &python.signature)
        .env("PYO3_BUILD_EXTENSION_MODULE", "1");
    Ok(())
}

/// The Python interpreter the wheel is built for: `PYTHON`, default `python3` on PATH.
pub struct WheelPython {
    /// Its path as it reports it (`sys.executable`), which maturin is given.
    pub executable: String,
    /// Implementation, version and pointer width as maturin names them: `cpython-3.11-64bit`.
    pub signature: String,
}

impl WheelPython {
    /// Asks the interpreter.
    pub fn find() -> Result<Self, String> {
        let program = std::env::var_os("PYTHON").unwrap_or_else(|| "python3".into());
        let out = run(Command::new(&program).args([
            "-c",
            "import struct, sys; v = sys.version_info; \
             print(sys.executable); \
             print(f'{sys.implementation.name}-{v[0]}.{v[1]}-{8 * struct.calcsize(\"P\")}bit')",
        ]))
        .map_err(|e| format!("{e} (the wheel's interpreter: set PYTHON)"))?;
        let text = String::from_utf8_lossy(&out);
        let mut lines = text.lines();
        match (lines.next(), lines.next()) {
            (Some(executable), Some(signature)) if !executable.is_empty() => Ok(Self {
                executable: executable.to_string(),
                signature: signature.to_string(),
            }),
            _ => Err(format!(
                "{} did not report its executable: {text:?}",
                program.to_string_lossy()
            )),
        }
    }
}

/// Writes (when missing or different) and returns `target/portable/cc-x86_64-linux-gnu.2.17`: a
/// linker that runs zig through cargo-zigbuild, as cargo-zigbuild's own wrapper does (its
/// `zig cc` mends the arguments zig does not take), for glibc [`PORTABLE_GLIBC`].
pub fn portable_linker(target: &std::path::Path) -> Result<PathBuf, String> {
    let dir = portable_dir(target);
    std::fs::create_dir_all(&dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let path = dir.join(format!("cc-x86_64-linux-gnu.{PORTABLE_GLIBC}"));
    let script = format!(
        "#!/bin/sh\n# Written by cargo xtask: the linker of the portable builds (the FMUs and the \
         wheel's module).\nexec cargo-zigbuild zig cc -- -g -fno-sanitize=all -target \
         x86_64-linux-gnu.{PORTABLE_GLIBC} \"$@\"\n"
    );
    if std::fs::read_to_string(&path).ok().as_deref() != Some(script.as_str()) {
        std::fs::write(&path, &script)
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755))
                .map_err(|e| e.to_string())?;
        }
    }
    Ok(path)
}

/// Packs the FMU of standard `s` from the build in `tools`; returns its path.
fn pack(
    s: &Standard,
    root: &std::path::Path,
    target: &std::path::Path,
    tools: &std::path::Path,
    build: Build,
) -> Result<PathBuf, String> {
    let (folder, built, packed) = platform(s)?;
    let library_path = tools.join(&built);
    let md_tool = tools.join(format!("{}{}", s.md_tool, std::env::consts::EXE_SUFFIX));
    let xml = run(Command::new(&md_tool).arg("xml"))?;
    // The FMI 2.0 tool writes an HTML table; the FMI 3.0 one the Markdown table of docs/fmu.md.
    let (doc_name, doc) = if s.identifier == "SafeHri" {
        (
            "documentation/index.html",
            run(Command::new(&md_tool).arg("html"))?,
        )
    } else {
        (
            "documentation/variables.md",
            run(Command::new(&md_tool).arg("md"))?,
        )
    };
    let library = std::fs::read(&library_path)
        .map_err(|e| format!("cannot read {}: {e}", library_path.display()))?;
    let read =
        |name: &str| std::fs::read(root.join(name)).map_err(|e| format!("cannot read {name}: {e}"));
    let weights = read("assets/mlp_default.json")?;
    let license_mit = read("LICENSE-MIT")?;
    let license_apache = read("LICENSE-APACHE")?;

    let out_dir = target.join("fmu");
    std::fs::create_dir_all(&out_dir).map_err(|e| e.to_string())?;
    let path = out_dir.join(format!("{}.fmu", s.identifier));
    let tmp = out_dir.join(format!("{}.fmu.part", s.identifier));
    let file = File::create(&tmp).map_err(|e| format!("cannot create {}: {e}", tmp.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let deflate = SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        .unix_permissions(0o644);
    let exec = deflate.unix_permissions(0o755);
    let z = |e: zip::result::ZipError| format!("zip: {e}");
    let resources_note = "resources: mlp_weights.json holds the neural-network human \
                          model (human_model = 1), as made by `safehri train-mlp`. Replace it to \
                          use other weights; without it the FMU uses the same built-in weights.\n";
    let binary = format!("binaries/{folder}/{packed}");
    let entries: [(&str, &[u8], SimpleFileOptions); 7] = [
        ("modelDescription.xml", &xml, deflate),
        (&binary, &library, exec),
        (doc_name, &doc, deflate),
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
    let xml_copy = if s.identifier == "SafeHri" {
        "modelDescription.xml".to_string()
    } else {
        format!("modelDescription-{}.xml", s.identifier)
    };
    std::fs::write(out_dir.join(xml_copy), &xml).map_err(|e| e.to_string())?;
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
