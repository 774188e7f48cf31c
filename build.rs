//! Build script of the safehri package: gives the C library (the cdylib, libsafehri.so) its
//! SONAME, so that programs record `libsafehri.so.0` and keep working with any later library
//! of the same ABI. The ABI changes additively only (SAFEHRI_ABI_VERSION counts the
//! additions), so the SONAME's number changes only if that rule is ever broken.

/// The number in the SONAME.
const SONAME_VERSION: u32 = 0;

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    let os = std::env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    // Only with the C ABI (`capi`): cargo passes this link argument on to the cdylibs that
    // link the package, and the FMU binaries (built without `capi`) must carry their own
    // SONAME, not the C library's.
    let capi = std::env::var_os("CARGO_FEATURE_CAPI").is_some();
    if capi && (os == "linux" || os == "android" || os.ends_with("bsd")) {
        println!("cargo:rustc-cdylib-link-arg=-Wl,-soname,libsafehri.so.{SONAME_VERSION}");
    }
}
