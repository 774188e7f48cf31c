//! Build script of the FMI 2.0 glue: the binary's own SONAME, SafeHri.so. Without it the
//! shared object would carry the C library's (`libsafehri.so.0`, which cargo passes on from
//! the safehri package's build script), and a host that links the C library and loads the FMU
//! could bind the wrong one. The last -soname on the link line wins.

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    let os = std::env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    if os == "linux" || os == "android" || os.ends_with("bsd") {
        println!("cargo:rustc-cdylib-link-arg=-Wl,-soname,SafeHri.so");
    }
}
