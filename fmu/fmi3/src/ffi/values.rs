//! fmi3Get{VariableType} and fmi3Set{VariableType}: each value reference is a scalar or an
//! array of `humans` elements (row-major, one after the other in `values`); `nValues` must be
//! the total. Types without variables (Float32, Int8 to Int64 but Int32, UInt8 to UInt32,
//! Binary) accept only empty lists. A Set applies all values or none.
#![allow(non_snake_case, clippy::missing_safety_doc)]

use super::{run, slice, slice_mut};
use crate::calls::Call;
use crate::types::*;
use crate::variables::{by_vr3, Elements, Type3, HUMANS_VR};
use safehri_fmu::instance::Instance;
use safehri_fmu::mode::Mode;
use safehri_fmu::types::{Kind, Value};
use std::ffi::CString;

/// One value of a Get or Set: the FMU's time or a scalar of the neutral table.
#[derive(Clone, Copy)]
enum Target {
    Time,
    Scalar(u32),
}

/// The values behind `vrs`, which must be of type `ty`, in order; their number must be
/// `n_values`.
fn targets(
    inst: &Instance,
    vrs: &[u32],
    ty: Type3,
    n_values: usize,
) -> Result<Vec<Target>, String> {
    let humans = inst.model.params.config.humans;
    let mut out = Vec::with_capacity(n_values);
    for &vr in vrs {
        let v = by_vr3(vr).ok_or_else(|| format!("unknown value reference {vr}"))?;
        if v.ty != ty {
            return Err(format!(
                "variable `{}` (vr {vr}) is {}, not {}",
                v.name,
                v.ty.name(),
                ty.name()
            ));
        }
        match &v.elements {
            Elements::Time => out.push(Target::Time),
            Elements::Scalar(i) => out.push(Target::Scalar(*i)),
            Elements::PerPerson(refs) => {
                out.extend(refs[..humans].iter().map(|i| Target::Scalar(*i)))
            }
        }
    }
    if out.len() != n_values {
        return Err(format!(
            "nValues = {n_values}, but the {} value references hold {} values (arrays have \
             humans = {humans} elements)",
            vrs.len(),
            out.len()
        ));
    }
    Ok(out)
}

/// The current value of each target, converted.
///
/// # Safety
/// `c` is NULL or a live instance; `vr` and `values` hold `nvr` and `n_values` elements.
unsafe fn get_values<T>(
    c: Fmi3Instance,
    ty: Type3,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *mut T,
    n_values: usize,
    convert: impl Fn(Value) -> T,
) -> Fmi3Status {
    // SAFETY: forwarded (the contract; `slice`/`slice_mut` refuse NULL and misaligned).
    unsafe {
        run(
            c,
            Call::GetValues,
            &format!("fmi3Get{}", ty.name()),
            |inst| {
                let vrs = slice(vr, nvr, "valueReferences")?;
                let out = slice_mut(values, n_values, "values")?;
                let kind = kind_of(ty);
                for (o, t) in out.iter_mut().zip(targets(inst, vrs, ty, n_values)?) {
                    *o = convert(match t {
                        Target::Time => Value::Real(inst.model.time),
                        Target::Scalar(i) => inst.get(i, kind)?,
                    });
                }
                Ok(FMI3_OK)
            },
        )
    }
}

/// Sets every target's value or none.
///
/// # Safety
/// As `get_values`.
unsafe fn set_values<T: Copy>(
    c: Fmi3Instance,
    ty: Type3,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *const T,
    n_values: usize,
    convert: impl Fn(T) -> Result<Value, String>,
) -> Fmi3Status {
    // SAFETY: forwarded (the contract; `slice` refuses NULL and misaligned).
    unsafe {
        run(
            c,
            Call::SetValues,
            &format!("fmi3Set{}", ty.name()),
            |inst| {
                let vrs = slice(vr, nvr, "valueReferences")?;
                let vals = slice(values, n_values, "values")?;
                if vrs.contains(&HUMANS_VR)
                    && !matches!(inst.model.mode, Mode::Instantiated | Mode::Configuration)
                {
                    return Err(
                        "`humans` is a structural parameter: set it after instantiation or \
                            in Configuration Mode; nothing was applied"
                            .into(),
                    );
                }
                let mut pairs = Vec::with_capacity(n_values);
                for (t, v) in targets(inst, vrs, ty, n_values)?.into_iter().zip(vals) {
                    match t {
                        Target::Time => {
                            return Err("`time` is the independent variable: it cannot be set; \
                                    nothing was applied"
                                .into())
                        }
                        Target::Scalar(i) => pairs.push((i, convert(*v)?)),
                    }
                }
                inst.set(&pairs)?;
                Ok(FMI3_OK)
            },
        )
    }
}

fn kind_of(ty: Type3) -> Kind {
    match ty {
        Type3::Float64 => Kind::Real,
        Type3::Int32 | Type3::UInt64 => Kind::Integer,
        Type3::Boolean => Kind::Boolean,
        Type3::String => Kind::String,
    }
}

/// fmi3GetFloat64.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetFloat64(
    instance: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *mut f64,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract (see the `ffi` module's # Safety).
    unsafe {
        get_values(
            instance,
            Type3::Float64,
            vr,
            nvr,
            values,
            n_values,
            |v| match v {
                Value::Real(x) => x,
                _ => f64::NAN,
            },
        )
    }
}

/// fmi3GetInt32.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetInt32(
    instance: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *mut i32,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract (see the `ffi` module's # Safety).
    unsafe {
        get_values(
            instance,
            Type3::Int32,
            vr,
            nvr,
            values,
            n_values,
            |v| match v {
                Value::Integer(i) => i,
                _ => 0,
            },
        )
    }
}

/// fmi3GetUInt64 (the structural parameter `humans`).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetUInt64(
    instance: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *mut u64,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract (see the `ffi` module's # Safety).
    unsafe {
        get_values(
            instance,
            Type3::UInt64,
            vr,
            nvr,
            values,
            n_values,
            |v| match v {
                Value::Integer(i) => i.max(0) as u64,
                _ => 0,
            },
        )
    }
}

/// fmi3GetBoolean.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetBoolean(
    instance: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *mut Fmi3Boolean,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract (see the `ffi` module's # Safety).
    unsafe {
        get_values(instance, Type3::Boolean, vr, nvr, values, n_values, |v| {
            u8::from(v == Value::Boolean(true))
        })
    }
}

/// fmi3GetString: the `config` text (valid until the next fmi3GetString on this instance).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetString(
    instance: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *mut Fmi3String,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract (see the `ffi` module's # Safety).
    unsafe {
        run(instance, Call::GetValues, "fmi3GetString", |inst| {
            let vrs = slice(vr, nvr, "valueReferences")?;
            let out = slice_mut(values, n_values, "values")?;
            let mut texts = Vec::with_capacity(n_values);
            for t in targets(inst, vrs, Type3::String, n_values)? {
                let Target::Scalar(i) = t else {
                    unreachable!("time is a Float64")
                };
                let text = inst.get_text(i)?;
                texts.push(CString::new(text.replace('\0', " ")).unwrap_or_default());
            }
            for (o, t) in out.iter_mut().zip(&texts) {
                *o = t.as_ptr();
            }
            inst.strings = texts;
            Ok(FMI3_OK)
        })
    }
}

/// fmi3SetFloat64.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetFloat64(
    instance: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *const f64,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract (see the `ffi` module's # Safety).
    unsafe {
        set_values(instance, Type3::Float64, vr, nvr, values, n_values, |x| {
            Ok(Value::Real(x))
        })
    }
}

/// fmi3SetInt32.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetInt32(
    instance: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *const i32,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract (see the `ffi` module's # Safety).
    unsafe {
        set_values(instance, Type3::Int32, vr, nvr, values, n_values, |i| {
            Ok(Value::Integer(i))
        })
    }
}

/// fmi3SetUInt64 (the structural parameter `humans`).
#[no_mangle]
pub unsafe extern "C" fn fmi3SetUInt64(
    instance: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *const u64,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract (see the `ffi` module's # Safety).
    unsafe {
        set_values(instance, Type3::UInt64, vr, nvr, values, n_values, |u| {
            i32::try_from(u)
                .map(Value::Integer)
                .map_err(|_| format!("`humans` = {u} is out of range; nothing was applied"))
        })
    }
}

/// fmi3SetBoolean.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetBoolean(
    instance: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *const Fmi3Boolean,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract (see the `ffi` module's # Safety).
    unsafe {
        set_values(instance, Type3::Boolean, vr, nvr, values, n_values, |b| {
            Ok(Value::Boolean(b != 0))
        })
    }
}

/// fmi3SetString: the `config` text (before fmi3ExitInitializationMode).
#[no_mangle]
pub unsafe extern "C" fn fmi3SetString(
    instance: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *const Fmi3String,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract (see the `ffi` module's # Safety).
    unsafe {
        run(instance, Call::SetValues, "fmi3SetString", |inst| {
            let vrs = slice(vr, nvr, "valueReferences")?;
            let vals = slice(values, n_values, "values")?;
            let mut pairs = Vec::with_capacity(n_values);
            for (t, p) in targets(inst, vrs, Type3::String, n_values)?
                .into_iter()
                .zip(vals)
            {
                let Target::Scalar(i) = t else {
                    unreachable!("time is a Float64")
                };
                let text = super::opt_str(*p).ok_or("a value is NULL; nothing was applied")?;
                let text = text
                    .to_str()
                    .map_err(|_| "the config text is not UTF-8; nothing was applied")?;
                pairs.push((i, text.to_string()));
            }
            inst.set_texts(&pairs)?;
            Ok(FMI3_OK)
        })
    }
}

/// Get and Set of a type no variable has: only an empty list is accepted.
macro_rules! no_variables_of_type {
    ($($get:ident, $set:ident, $t:ty, $name:literal;)*) => {$(
        #[doc = concat!("fmi3Get", $name, ": no variable has this type (an empty list is OK).")]
        #[no_mangle]
        pub unsafe extern "C" fn $get(
            instance: Fmi3Instance,
            _vr: *const Fmi3ValueReference,
            nvr: usize,
            _values: *mut $t,
            _n_values: usize,
        ) -> Fmi3Status {
            // SAFETY: the FMI 3.0 contract (see the `ffi` module's # Safety).
            unsafe { none_of_type(instance, Call::GetValues, concat!("fmi3Get", $name), nvr) }
        }

        #[doc = concat!("fmi3Set", $name, ": no variable has this type (an empty list is OK).")]
        #[no_mangle]
        pub unsafe extern "C" fn $set(
            instance: Fmi3Instance,
            _vr: *const Fmi3ValueReference,
            nvr: usize,
            _values: *const $t,
            _n_values: usize,
        ) -> Fmi3Status {
            // SAFETY: the FMI 3.0 contract (see the `ffi` module's # Safety).
            unsafe { none_of_type(instance, Call::SetValues, concat!("fmi3Set", $name), nvr) }
        }
    )*};
}

/// The body of the Get and Set of a type without variables.
///
/// # Safety
/// `c` is NULL or a live instance.
unsafe fn none_of_type(c: Fmi3Instance, call: Call, name: &str, nvr: usize) -> Fmi3Status {
    let ty = name
        .trim_start_matches("fmi3Get")
        .trim_start_matches("fmi3Set");
    // SAFETY: forwarded (the contract).
    unsafe {
        run(c, call, name, |_| {
            if nvr == 0 {
                Ok(FMI3_OK)
            } else {
                Err(format!(
                    "no variable of this FMU is {ty} (they are Float64, Int32, UInt64, Boolean \
                     and String)"
                ))
            }
        })
    }
}

no_variables_of_type! {
    fmi3GetFloat32, fmi3SetFloat32, f32, "Float32";
    fmi3GetInt8, fmi3SetInt8, i8, "Int8";
    fmi3GetUInt8, fmi3SetUInt8, u8, "UInt8";
    fmi3GetInt16, fmi3SetInt16, i16, "Int16";
    fmi3GetUInt16, fmi3SetUInt16, u16, "UInt16";
    fmi3GetUInt32, fmi3SetUInt32, u32, "UInt32";
    fmi3GetInt64, fmi3SetInt64, i64, "Int64";
}

/// fmi3GetBinary: no variable is Binary (an empty list is OK).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetBinary(
    instance: Fmi3Instance,
    _vr: *const Fmi3ValueReference,
    nvr: usize,
    _value_sizes: *mut usize,
    _values: *mut Fmi3Binary,
    _n_values: usize,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract (see the `ffi` module's # Safety).
    unsafe { none_of_type(instance, Call::GetValues, "fmi3GetBinary", nvr) }
}

/// fmi3SetBinary: no variable is Binary (an empty list is OK).
#[no_mangle]
pub unsafe extern "C" fn fmi3SetBinary(
    instance: Fmi3Instance,
    _vr: *const Fmi3ValueReference,
    nvr: usize,
    _value_sizes: *const usize,
    _values: *const Fmi3Binary,
    _n_values: usize,
) -> Fmi3Status {
    // SAFETY: the FMI 3.0 contract (see the `ffi` module's # Safety).
    unsafe { none_of_type(instance, Call::SetValues, "fmi3SetBinary", nvr) }
}
