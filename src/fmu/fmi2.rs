//! The FMI 2.0.4 co-simulation interface (FMI 2.0.4 §2.1 common functions, §4.2 co-simulation):
//! all 34 `fmi2*` functions of a co-simulation FMU, because hosts (FMPy among them) bind every
//! one of them. The ones this FMU does not provide (Integer/Boolean/String variables, FMU-state
//! serialization, derivatives, asynchronous steps) return `fmi2Error` with a logged message.
//!
//! Every function runs inside [`ffi::entry`] (null instance, state machine, panics, logging).
//! Functions that are refused outright are declared with only the arguments they read (the
//! instance, and for the getters and setters the count): under the C calling convention the
//! caller passes and cleans up the rest, so reading fewer arguments is sound.

#![allow(clippy::missing_safety_doc)] // the safety contract of every function is the FMI standard's

use super::description::FmiVersion;
use super::ffi::{self, ERROR, Fmi2Logger, Instance, Logger, OK, Refusal};
use super::guard::{Call, State};
use super::tank::{Snapshot, StepFailure};
use std::ffi::{CString, c_char, c_int, c_void};

/// fmi2CallbackFunctions (FMI 2.0.4 §2.1.5).
#[repr(C)]
pub struct CallbackFunctions {
    logger: Option<Fmi2Logger>,
    allocate_memory: *mut c_void,
    free_memory: *mut c_void,
    step_finished: *mut c_void,
    component_environment: *mut c_void,
}

const CO_SIMULATION: c_int = 1;

#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// The path of a `file:` URI (FMI 2.0.4 §2.1.5: `fmuResourceLocation`), percent-decoded.
fn uri_path(uri: &str) -> Result<std::path::PathBuf, String> {
    let rest = uri
        .strip_prefix("file://localhost")
        .or_else(|| uri.strip_prefix("file://"))
        .or_else(|| uri.strip_prefix("file:"))
        .ok_or_else(|| format!("the resource location '{uri}' is not a file: URI"))?;
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%'
            && let Some(b) = bytes
                .get(i + 1..i + 3)
                .and_then(|h| std::str::from_utf8(h).ok())
                .and_then(|h| u8::from_str_radix(h, 16).ok())
        {
            out.push(b);
            i += 3;
            continue;
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8(out)
        .map(std::path::PathBuf::from)
        .map_err(|_| format!("the resource location '{uri}' is not UTF-8 after decoding"))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    resource_location: *const c_char,
    functions: *const CallbackFunctions,
    _visible: c_int,
    logging_on: c_int,
) -> *mut c_void {
    let result = std::panic::catch_unwind(|| {
        // SAFETY: FMI 2.0.4 §2.1.5: null or valid strings and callback structure.
        let (name, guid, location) = unsafe {
            (
                ffi::text(instance_name),
                ffi::text(guid),
                ffi::text(resource_location),
            )
        };
        let (cb, env) = if functions.is_null() {
            (None, std::ptr::null_mut())
        } else {
            // SAFETY: as above.
            let f = unsafe { &*functions };
            (f.logger, f.component_environment)
        };
        let logger = Logger::Fmi2 {
            cb,
            env,
            name: CString::new(name.clone().unwrap_or_default()).unwrap_or_default(),
        };
        let fail = |msg: String| {
            logger.log(ERROR, "logStatusError", &format!("fmi2Instantiate: {msg}"));
            std::ptr::null_mut()
        };
        if functions.is_null() || cb.is_none() {
            return fail("no callback functions (a logger is required by FMI 2.0)".into());
        }
        if name.as_deref().is_none_or(str::is_empty) {
            return fail("the instance name must be a non-empty string".into());
        }
        if fmu_type != CO_SIMULATION {
            return fail(format!(
                "fmuType {fmu_type}: this FMU supports co-simulation only (fmi2CoSimulation = 1)"
            ));
        }
        let Some(location) = location else {
            return fail("no resource location was given".into());
        };
        let tank = match uri_path(&location)
            .and_then(|dir| ffi::load_tank(FmiVersion::V2, &dir, guid.as_deref()))
        {
            Ok(t) => t,
            Err(e) => return fail(e),
        };
        let inst = Box::new(Instance {
            state: State::Instantiated,
            tank,
            logger,
            logging_on: logging_on != 0,
            prefix: "fmi2",
        });
        inst.event("instantiated");
        Box::into_raw(inst) as *mut c_void
    });
    result.unwrap_or(std::ptr::null_mut())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeInstance(c: *mut c_void) {
    if c.is_null() {
        return;
    }
    // SAFETY: `c` came from fmi2Instantiate and is freed once (FMI 2.0.4 §2.1.5).
    let _ = std::panic::catch_unwind(|| drop(unsafe { Box::from_raw(c as *mut Instance) }));
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: *mut c_void,
    logging_on: c_int,
    _n_categories: usize,
    _categories: *const *const c_char,
) -> c_int {
    unsafe {
        ffi::entry(c, Call::SetDebugLogging, "SetDebugLogging", |i| {
            i.logging_on = logging_on != 0;
            Ok(OK)
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: *mut c_void,
    _tolerance_defined: c_int,
    _tolerance: f64,
    start_time: f64,
    _stop_time_defined: c_int,
    _stop_time: f64,
) -> c_int {
    unsafe {
        ffi::entry(c, Call::SetupExperiment, "SetupExperiment", |i| {
            i.tank.set_start_time(start_time).map_err(Refusal::Usage)?;
            Ok(OK)
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: *mut c_void) -> c_int {
    unsafe {
        ffi::entry(
            c,
            Call::EnterInitializationMode,
            "EnterInitializationMode",
            |_| Ok(OK),
        )
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: *mut c_void) -> c_int {
    unsafe {
        ffi::entry(
            c,
            Call::ExitInitializationMode,
            "ExitInitializationMode",
            |i| {
                i.tank.ensure_run().map_err(Refusal::Usage)?;
                i.event("initialized: the tank is built");
                Ok(OK)
            },
        )
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Terminate(c: *mut c_void) -> c_int {
    unsafe { ffi::entry(c, Call::Terminate, "Terminate", |_| Ok(OK)) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Reset(c: *mut c_void) -> c_int {
    unsafe {
        ffi::entry(c, Call::Reset, "Reset", |i| {
            i.tank.reset();
            Ok(OK)
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetReal(
    c: *mut c_void,
    vr: *const u32,
    nvr: usize,
    value: *mut f64,
) -> c_int {
    unsafe {
        ffi::entry(c, Call::GetValues, "GetReal", |i| {
            let (Some(vrs), Some(out)) = (ffi::slice(vr, nvr), ffi::slice_mut(value, nvr)) else {
                return Err(Refusal::Usage(format!(
                    "null value-reference or value array for {nvr} values"
                )));
            };
            i.tank.get(vrs, out).map_err(Refusal::Usage)?;
            Ok(OK)
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetReal(
    c: *mut c_void,
    vr: *const u32,
    nvr: usize,
    value: *const f64,
) -> c_int {
    unsafe {
        ffi::entry(c, Call::SetValues, "SetReal", |i| {
            let (Some(vrs), Some(vals)) = (ffi::slice(vr, nvr), ffi::slice(value, nvr)) else {
                return Err(Refusal::Usage(format!(
                    "null value-reference or value array for {nvr} values"
                )));
            };
            i.tank.set(i.state, vrs, vals).map_err(Refusal::Usage)?;
            Ok(OK)
        })
    }
}

/// Getters and setters of the types this FMU has no variable of: zero values is fine, any
/// value reference is an error.
macro_rules! no_variables_of_type {
    ($($name:ident: $call:expr, $what:literal;)*) => {$(
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(c: *mut c_void, _vr: *const u32, nvr: usize) -> c_int {
            unsafe {
                ffi::entry(c, $call, &stringify!($name)[4..], |_| {
                    if nvr == 0 {
                        Ok(OK)
                    } else {
                        Err(Refusal::Usage(format!(
                            "this FMU has no {} variables (all its variables are Real)",
                            $what
                        )))
                    }
                })
            }
        }
    )*};
}

no_variables_of_type! {
    fmi2GetInteger: Call::GetValues, "Integer";
    fmi2GetBoolean: Call::GetValues, "Boolean";
    fmi2GetString: Call::GetValues, "String";
    fmi2SetInteger: Call::SetValues, "Integer";
    fmi2SetBoolean: Call::SetValues, "Boolean";
    fmi2SetString: Call::SetValues, "String";
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DoStep(
    c: *mut c_void,
    t: f64,
    h: f64,
    _no_set_prior_state: c_int,
) -> c_int {
    unsafe {
        ffi::entry(c, Call::DoStep, "DoStep", |i| {
            i.tank.do_step(t, h).map_err(|e| match e {
                StepFailure::Usage(m) => Refusal::Usage(m),
                StepFailure::Failed(m) => Refusal::Failed(m),
            })?;
            Ok(OK)
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetFMUstate(c: *mut c_void, state: *mut *mut c_void) -> c_int {
    unsafe {
        ffi::entry(c, Call::GetState, "GetFMUstate", |i| {
            if state.is_null() {
                return Err(Refusal::Usage("null FMUstate pointer".into()));
            }
            save_into(i, state)
        })
    }
}

/// Saves the instance's state into `*slot` (in place when it already holds one of ours).
///
/// # Safety
/// `slot` is valid; `*slot` is null or a state this library returned.
pub unsafe fn save_into(i: &mut Instance, slot: *mut *mut c_void) -> Result<c_int, Refusal> {
    let snap = i.tank.save().map_err(Refusal::Usage)?;
    // SAFETY: the caller's contract.
    unsafe {
        if (*slot).is_null() {
            *slot = Box::into_raw(Box::new(snap)) as *mut c_void;
        } else {
            *(*slot as *mut Snapshot) = snap;
        }
    }
    i.event("FMU state saved");
    Ok(OK)
}

/// Restores a state saved by [`save_into`].
///
/// # Safety
/// `state` is null or a state this library returned and has not freed.
pub unsafe fn restore_from(i: &mut Instance, state: *mut c_void) -> Result<c_int, Refusal> {
    if state.is_null() {
        return Err(Refusal::Usage("null FMU state".into()));
    }
    // SAFETY: the caller's contract.
    let snap = unsafe { &*(state as *const Snapshot) };
    i.tank.restore(snap).map_err(Refusal::Usage)?;
    i.event(&format!("FMU state restored (t = {} s)", i.tank.time()));
    Ok(OK)
}

/// Frees a saved state and nulls the slot.
///
/// # Safety
/// `slot` is null or valid; `*slot` is null or a state this library returned.
pub unsafe fn free_state(slot: *mut *mut c_void) -> Result<c_int, Refusal> {
    // SAFETY: the caller's contract.
    unsafe {
        if !slot.is_null() && !(*slot).is_null() {
            drop(Box::from_raw(*slot as *mut Snapshot));
            *slot = std::ptr::null_mut();
        }
    }
    Ok(OK)
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetFMUstate(c: *mut c_void, state: *mut c_void) -> c_int {
    unsafe { ffi::entry(c, Call::SetState, "SetFMUstate", |i| restore_from(i, state)) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: *mut c_void, state: *mut *mut c_void) -> c_int {
    unsafe { ffi::entry(c, Call::FreeState, "FreeFMUstate", |_| free_state(state)) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealStatus(c: *mut c_void, kind: c_int, value: *mut f64) -> c_int {
    const LAST_SUCCESSFUL_TIME: c_int = 2;
    unsafe {
        ffi::entry(c, Call::GetValues, "GetRealStatus", |i| {
            if kind != LAST_SUCCESSFUL_TIME || value.is_null() {
                return Err(Refusal::Usage(format!(
                    "status kind {kind}: only fmi2LastSuccessfulTime (2) is a Real status"
                )));
            }
            *value = i.tank.time();
            Ok(OK)
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: *mut c_void,
    kind: c_int,
    value: *mut c_int,
) -> c_int {
    const TERMINATED: c_int = 3;
    unsafe {
        ffi::entry(c, Call::GetValues, "GetBooleanStatus", |_| {
            if kind != TERMINATED || value.is_null() {
                return Err(Refusal::Usage(format!(
                    "status kind {kind}: only fmi2Terminated (3) is a Boolean status"
                )));
            }
            *value = 0;
            Ok(OK)
        })
    }
}

/// Functions this FMU does not provide, with why.
macro_rules! unsupported {
    ($($name:ident: $why:literal;)*) => {$(
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(c: *mut c_void) -> c_int {
            unsafe { ffi::unsupported(c, &stringify!($name)[4..], $why) }
        }
    )*};
}

unsupported! {
    fmi2SerializedFMUstateSize: "canSerializeFMUstate is false";
    fmi2SerializeFMUstate: "canSerializeFMUstate is false";
    fmi2DeSerializeFMUstate: "canSerializeFMUstate is false";
    fmi2GetDirectionalDerivative: "providesDirectionalDerivative is false";
    fmi2SetRealInputDerivatives: "canInterpolateInputs is false";
    fmi2GetRealOutputDerivatives: "maxOutputDerivativeOrder is 0";
    fmi2CancelStep: "DoStep always completes before it returns";
    fmi2GetStatus: "DoStep always completes before it returns";
    fmi2GetIntegerStatus: "there is no Integer status";
    fmi2GetStringStatus: "there is no String status";
}

#[cfg(test)]
mod tests {
    use super::uri_path;

    #[test]
    fn resource_uris_become_paths() {
        assert_eq!(
            uri_path("file:///tmp/a%20b/resources").unwrap(),
            std::path::PathBuf::from("/tmp/a b/resources")
        );
        assert_eq!(
            uri_path("file://localhost/x/").unwrap(),
            std::path::PathBuf::from("/x/")
        );
        assert!(uri_path("http://x").is_err());
    }
}
