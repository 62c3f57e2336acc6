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
use super::ffi::{self, ERROR, Fmi2Logger, Instance, Logger, OK, Refusal, unsupported_functions};
use super::guard::{Call, State};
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
    // SAFETY: FMI 2.0.4 §2.1.5: `c` came from fmi2Instantiate and is freed once.
    unsafe { ffi::free_instance(c) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: *mut c_void,
    logging_on: c_int,
    _n_categories: usize,
    _categories: *const *const c_char,
) -> c_int {
    unsafe { ffi::set_debug_logging(c, logging_on != 0) }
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
    unsafe { ffi::set_start_time(c, Call::SetupExperiment, "SetupExperiment", start_time) }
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
    unsafe { ffi::exit_initialization(c, "initialized: the tank is built") }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Terminate(c: *mut c_void) -> c_int {
    unsafe { ffi::terminate(c) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Reset(c: *mut c_void) -> c_int {
    unsafe { ffi::reset(c) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetReal(
    c: *mut c_void,
    vr: *const u32,
    nvr: usize,
    value: *mut f64,
) -> c_int {
    unsafe { ffi::get_values(c, "GetReal", vr, nvr, value, nvr) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetReal(
    c: *mut c_void,
    vr: *const u32,
    nvr: usize,
    value: *const f64,
) -> c_int {
    unsafe { ffi::set_values(c, "SetReal", vr, nvr, value, nvr) }
}

/// Getters and setters of the types this FMU has no variable of ([`ffi::no_values`]).
macro_rules! no_variables_of_type {
    ($($name:ident: $call:expr, $what:literal;)*) => {$(
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(c: *mut c_void, _vr: *const u32, nvr: usize) -> c_int {
            unsafe { ffi::no_values(c, $call, &stringify!($name)[4..], nvr, $what, "Real") }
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
            i.tank.do_step(t, h)?;
            Ok(OK)
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetFMUstate(c: *mut c_void, state: *mut *mut c_void) -> c_int {
    unsafe { ffi::save_state(c, "GetFMUstate", state) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetFMUstate(c: *mut c_void, state: *mut c_void) -> c_int {
    unsafe { ffi::restore_state(c, "SetFMUstate", state) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: *mut c_void, state: *mut *mut c_void) -> c_int {
    unsafe { ffi::free_state(c, "FreeFMUstate", state) }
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

unsupported_functions! {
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
