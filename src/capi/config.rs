//! `SafeHriConfig`: the default configuration, configurations from TOML or JSON text, numeric
//! fields by dotted path, and the text back.

use super::boundary::{
    get_mut, get_name, get_ref, get_str, guard, guard_void, put, CResult, Failure,
};
use super::SafeHriStatus::{self, *};
use crate::config::Config;
use std::ffi::c_char;

/// An agent configuration (opaque). Create it with `safehri_config_new_default`,
/// `safehri_config_from_toml` or `safehri_config_from_json`, release it with
/// `safehri_config_free`. An agent copies its configuration: the config may be freed or
/// changed once the agent exists.
pub struct SafeHriConfig {
    pub(crate) inner: Config,
}

/// Boxes `config` into `*out`.
///
/// # Safety
/// `out` is NULL or valid for writes.
unsafe fn emit(config: Config, out: *mut *mut SafeHriConfig) -> CResult {
    // SAFETY: `out` is NULL or valid for writes (the contract); `put` refuses NULL and
    // misaligned, so after it `out` is writable.
    unsafe {
        put(out, "out", std::ptr::null_mut())?;
        *out = Box::into_raw(Box::new(SafeHriConfig { inner: config }));
    }
    Ok(())
}

/// Writes the default configuration (the paper's planar scene with one human) to `*out`.
///
/// # Safety
/// `out` is NULL or valid for writes of a pointer.
#[no_mangle]
pub unsafe extern "C" fn safehri_config_new_default(out: *mut *mut SafeHriConfig) -> SafeHriStatus {
    // SAFETY: the caller's contract: `out` is NULL or valid for writes of a pointer.
    guard("safehri_config_new_default", || unsafe {
        emit(Config::default(), out)
    })
}

/// Parses NUL-terminated TOML text (missing fields take their defaults) and validates it. On
/// failure `*out` is set to NULL and the status is `SAFEHRI_STATUS_PARSE` (syntax, unknown
/// field, not UTF-8) or `SAFEHRI_STATUS_INVALID_CONFIG` (the message names the field).
///
/// # Safety
/// `text` is NULL or a NUL-terminated string; `out` is NULL or valid for writes of a pointer.
#[no_mangle]
pub unsafe extern "C" fn safehri_config_from_toml(
    text: *const c_char,
    out: *mut *mut SafeHriConfig,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `text` is NULL or a NUL-terminated string; `out` is NULL or
    // valid for writes of a pointer.
    guard("safehri_config_from_toml", || unsafe {
        put(out, "out", std::ptr::null_mut())?;
        let config = Config::from_toml(get_str(text, "text")?)?;
        emit(config, out)
    })
}

/// As `safehri_config_from_toml`, for JSON text.
///
/// # Safety
/// `text` is NULL or a NUL-terminated string; `out` is NULL or valid for writes of a pointer.
#[no_mangle]
pub unsafe extern "C" fn safehri_config_from_json(
    text: *const c_char,
    out: *mut *mut SafeHriConfig,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `text` is NULL or a NUL-terminated string; `out` is NULL or
    // valid for writes of a pointer.
    guard("safehri_config_from_json", || unsafe {
        put(out, "out", std::ptr::null_mut())?;
        let config = Config::from_json(get_str(text, "text")?)?;
        emit(config, out)
    })
}

/// Releases a configuration; NULL is accepted and ignored.
///
/// # Safety
/// `config` is NULL or a pointer from safehri that has not been freed yet.
#[no_mangle]
pub unsafe extern "C" fn safehri_config_free(config: *mut SafeHriConfig) {
    // SAFETY: the caller's contract: `config` is NULL or a pointer from safehri that has not been
    // freed yet.
    guard_void("safehri_config_free", || unsafe {
        if !config.is_null() {
            drop(Box::from_raw(config));
        }
    })
}

fn json_path<'a>(
    value: &'a mut serde_json::Value,
    path: &str,
) -> CResult<&'a mut serde_json::Value> {
    let unknown = || {
        Failure::new(
            SAFEHRI_STATUS_INVALID_ARGUMENT,
            format!("`{path}` is not a numeric configuration field"),
        )
    };
    if path.is_empty() {
        return Err(unknown());
    }
    let pointer = format!("/{}", path.replace('.', "/"));
    match value.pointer_mut(&pointer) {
        Some(v) if v.is_number() => Ok(v),
        _ => Err(unknown()),
    }
}

/// Reads the numeric field at a dotted path (for example "dt", "safety.d_min",
/// "human.k1_p"; integer fields such as "dim" are converted to double).
/// `SAFEHRI_STATUS_INVALID_ARGUMENT` if the path names no numeric field (or is not UTF-8).
///
/// # Safety
/// `config` is NULL or a live config; `path` is NULL or a NUL-terminated string; `out` is
/// NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn safehri_config_get_number(
    config: *const SafeHriConfig,
    path: *const c_char,
    out: *mut f64,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `config` is NULL or a live config; `path` is NULL or a
    // NUL-terminated string; `out` is NULL or valid for writes.
    guard("safehri_config_get_number", || unsafe {
        let config = get_ref(config, "config")?;
        let path = get_name(path, "path")?;
        let mut value = serde_json::to_value(&config.inner)
            .map_err(|e| Failure::new(SAFEHRI_STATUS_PANIC, e.to_string()))?;
        let v = json_path(&mut value, path)?;
        put(out, "out", v.as_f64().unwrap_or(f64::NAN))
    })
}

/// Sets the numeric field at a dotted path and validates the result; on failure nothing
/// changes. Integer fields need an integral value. `SAFEHRI_STATUS_INVALID_ARGUMENT` for an
/// unknown or non-UTF-8 path or a non-integral value for an integer field, `SAFEHRI_STATUS_INVALID_CONFIG`
/// if the value is out of range (for example `dim` other than 2 or 3).
///
/// # Safety
/// `config` is NULL or a live config not used by another thread; `path` is NULL or a
/// NUL-terminated string.
#[no_mangle]
pub unsafe extern "C" fn safehri_config_set_number(
    config: *mut SafeHriConfig,
    path: *const c_char,
    value: f64,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `config` is NULL or a live config not used by another thread;
    // `path` is NULL or a NUL-terminated string.
    guard("safehri_config_set_number", || unsafe {
        let config = get_mut(config, "config")?;
        let path = get_name(path, "path")?;
        let mut tree = serde_json::to_value(&config.inner)
            .map_err(|e| Failure::new(SAFEHRI_STATUS_PANIC, e.to_string()))?;
        let slot = json_path(&mut tree, path)?;
        let integral = value.fract() == 0.0 && value.abs() < 9.0e15;
        *slot = if slot.is_u64() || slot.is_i64() {
            if !integral || (slot.is_u64() && value < 0.0) {
                return Err(Failure::new(
                    SAFEHRI_STATUS_INVALID_ARGUMENT,
                    format!("`{path}` is an integer field (>= 0), got {value}"),
                ));
            }
            if value < 0.0 {
                serde_json::Value::from(value as i64)
            } else {
                serde_json::Value::from(value as u64)
            }
        } else {
            match serde_json::Number::from_f64(value) {
                Some(n) => serde_json::Value::Number(n),
                None => {
                    return Err(Failure::new(
                        SAFEHRI_STATUS_INVALID_CONFIG,
                        format!("invalid config `{path}`: must be finite, got {value}"),
                    ))
                }
            }
        };
        let updated: Config = serde_json::from_value(tree)
            .map_err(|e| Failure::new(SAFEHRI_STATUS_INVALID_ARGUMENT, format!("`{path}`: {e}")))?;
        updated.validate()?;
        config.inner = updated;
        Ok(())
    })
}

/// Copies `text` plus a NUL into `buf` (size query when too small).
///
/// # Safety
/// `buf` is NULL or valid for writes of `capacity` bytes; `len` is NULL or valid for writes.
unsafe fn write_text(text: &str, buf: *mut c_char, capacity: usize, len: *mut usize) -> CResult {
    let needed = text.len() + 1;
    // SAFETY: `len` is NULL or valid for writes (the contract); `put` refuses NULL and
    // misaligned.
    unsafe { put(len, "len", needed) }?;
    if buf.is_null() || capacity < needed {
        return Err(Failure::new(
            SAFEHRI_STATUS_BUFFER_TOO_SMALL,
            format!("the text needs {needed} bytes (with its NUL), the buffer has {capacity}"),
        ));
    }
    // SAFETY: `buf` is not NULL and holds `capacity >= text.len() + 1` bytes (checked above,
    // valid for writes by the contract); `text` is a distinct Rust string, so no overlap.
    unsafe {
        std::ptr::copy_nonoverlapping(text.as_ptr(), buf.cast::<u8>(), text.len());
        *buf.add(text.len()) = 0;
    }
    Ok(())
}

/// Writes the configuration as NUL-terminated TOML into the caller's `buf` of `capacity`
/// bytes, and the size it needs (NUL included) into `*len`. With `buf` NULL or too small:
/// `SAFEHRI_STATUS_BUFFER_TOO_SMALL`, `*len` still set (the size query).
///
/// # Safety
/// `config` is NULL or a live config; `buf` is NULL or valid for writes of `capacity` bytes;
/// `len` is NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn safehri_config_to_toml(
    config: *const SafeHriConfig,
    buf: *mut c_char,
    capacity: usize,
    len: *mut usize,
) -> SafeHriStatus {
    // SAFETY: the caller's contract: `config` is NULL or a live config; `buf` is NULL or valid for
    // writes of `capacity` bytes; `len` is NULL or valid for writes.
    guard("safehri_config_to_toml", || unsafe {
        let config = get_ref(config, "config")?;
        write_text(&config.inner.to_toml(), buf, capacity, len)
    })
}

/// As `safehri_config_to_toml`, as JSON text.
///
/// # Safety
/// As `safehri_config_to_toml`.
#[no_mangle]
pub unsafe extern "C" fn safehri_config_to_json(
    config: *const SafeHriConfig,
    buf: *mut c_char,
    capacity: usize,
    len: *mut usize,
) -> SafeHriStatus {
    // SAFETY: the caller's contract, as `safehri_config_to_toml`'s
    guard("safehri_config_to_json", || unsafe {
        let config = get_ref(config, "config")?;
        let text = serde_json::to_string(&config.inner)
            .map_err(|e| Failure::new(SAFEHRI_STATUS_PANIC, e.to_string()))?;
        write_text(&text, buf, capacity, len)
    })
}
