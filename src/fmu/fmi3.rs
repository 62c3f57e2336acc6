//! The FMI 3.0 co-simulation interface (FMI 3.0 §2.3 common functions, §4 co-simulation),
//! without event mode, intermediate update or clocks. Every `fmi3*` function of the standard's
//! headers is exported, because hosts (FMPy among them) bind them all; the ones this FMU does
//! not provide (other variable types, serialization, derivatives, clocks, model exchange,
//! scheduled execution, event and configuration modes) return `fmi3Error` with a logged
//! message, and the other instantiate functions return null.
//!
//! As in [`super::fmi2`], every function runs inside [`ffi::entry`], and refused functions are
//! declared with only the leading arguments they read (sound under the C calling convention).

#![allow(clippy::missing_safety_doc)] // the safety contract of every function is the FMI standard's

use super::description::FmiVersion;
use super::ffi::{self, ERROR, Fmi3Logger, Instance, Logger, OK, Refusal, unsupported_functions};
use super::guard::{Call, State};
use std::ffi::{c_char, c_int, c_void};

#[unsafe(no_mangle)]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    _instance_name: *const c_char,
    token: *const c_char,
    resource_path: *const c_char,
    _visible: bool,
    logging_on: bool,
    event_mode_used: bool,
    early_return_allowed: bool,
    _required_intermediate: *const u32,
    _n_required_intermediate: usize,
    instance_environment: *mut c_void,
    log_message: Option<Fmi3Logger>,
    _intermediate_update: *mut c_void,
) -> *mut c_void {
    let result = std::panic::catch_unwind(|| {
        let logger = Logger::Fmi3 {
            cb: log_message,
            env: instance_environment,
        };
        let fail = |msg: String| {
            logger.log(
                ERROR,
                "logStatusError",
                &format!("fmi3InstantiateCoSimulation: {msg}"),
            );
            std::ptr::null_mut()
        };
        if event_mode_used {
            return fail(
                "eventModeUsed: this FMU has no event mode (hasEventMode is false)".into(),
            );
        }
        let _ = early_return_allowed; // never returns early: nothing to do either way
        // SAFETY: FMI 3.0 §2.3.1: null or valid strings.
        let (token, resources) = unsafe { (ffi::text(token), ffi::text(resource_path)) };
        let Some(resources) = resources else {
            return fail("no resource path was given".into());
        };
        let tank = match ffi::load_tank(
            FmiVersion::V3,
            std::path::Path::new(&resources),
            token.as_deref(),
        ) {
            Ok(t) => t,
            Err(e) => return fail(e),
        };
        let inst = Box::new(Instance {
            state: State::Instantiated,
            tank,
            logger,
            logging_on,
            prefix: "fmi3",
        });
        inst.event("instantiated");
        Box::into_raw(inst) as *mut c_void
    });
    result.unwrap_or(std::ptr::null_mut())
}

/// The instantiate functions of the interface types this FMU does not provide: null.
macro_rules! no_instance {
    ($($name:ident;)*) => {$(
        #[unsafe(no_mangle)]
        pub extern "C" fn $name() -> *mut c_void {
            std::ptr::null_mut()
        }
    )*};
}

no_instance! {
    fmi3InstantiateModelExchange;
    fmi3InstantiateScheduledExecution;
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3FreeInstance(c: *mut c_void) {
    // SAFETY: FMI 3.0 §2.3.1: `c` came from fmi3InstantiateCoSimulation and is freed once.
    unsafe { ffi::free_instance(c) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    c: *mut c_void,
    logging_on: bool,
    _n_categories: usize,
    _categories: *const *const c_char,
) -> c_int {
    unsafe { ffi::set_debug_logging(c, logging_on) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    c: *mut c_void,
    _tolerance_defined: bool,
    _tolerance: f64,
    start_time: f64,
    _stop_time_defined: bool,
    _stop_time: f64,
) -> c_int {
    unsafe {
        ffi::set_start_time(
            c,
            Call::EnterInitializationMode,
            "EnterInitializationMode",
            start_time,
        )
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3ExitInitializationMode(c: *mut c_void) -> c_int {
    unsafe { ffi::exit_initialization(c, "initialized: the tank is built; in step mode") }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3Terminate(c: *mut c_void) -> c_int {
    unsafe { ffi::terminate(c) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3Reset(c: *mut c_void) -> c_int {
    unsafe { ffi::reset(c) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetFloat64(
    c: *mut c_void,
    vr: *const u32,
    nvr: usize,
    values: *mut f64,
    n_values: usize,
) -> c_int {
    unsafe { ffi::get_values(c, "GetFloat64", vr, nvr, values, n_values) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetFloat64(
    c: *mut c_void,
    vr: *const u32,
    nvr: usize,
    values: *const f64,
    n_values: usize,
) -> c_int {
    unsafe { ffi::set_values(c, "SetFloat64", vr, nvr, values, n_values) }
}

/// Getters and setters of the types this FMU has no variable of ([`ffi::no_values`]).
macro_rules! no_variables_of_type {
    ($($name:ident: $call:expr;)*) => {$(
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(c: *mut c_void, _vr: *const u32, nvr: usize) -> c_int {
            unsafe {
                let (name, what) = (&stringify!($name)[4..], &stringify!($name)[7..]);
                ffi::no_values(c, $call, name, nvr, what, "Float64")
            }
        }
    )*};
}

no_variables_of_type! {
    fmi3GetFloat32: Call::GetValues;
    fmi3GetInt8: Call::GetValues;
    fmi3GetUInt8: Call::GetValues;
    fmi3GetInt16: Call::GetValues;
    fmi3GetUInt16: Call::GetValues;
    fmi3GetInt32: Call::GetValues;
    fmi3GetUInt32: Call::GetValues;
    fmi3GetInt64: Call::GetValues;
    fmi3GetUInt64: Call::GetValues;
    fmi3GetBoolean: Call::GetValues;
    fmi3GetString: Call::GetValues;
    fmi3GetBinary: Call::GetValues;
    fmi3GetClock: Call::GetValues;
    fmi3SetFloat32: Call::SetValues;
    fmi3SetInt8: Call::SetValues;
    fmi3SetUInt8: Call::SetValues;
    fmi3SetInt16: Call::SetValues;
    fmi3SetUInt16: Call::SetValues;
    fmi3SetInt32: Call::SetValues;
    fmi3SetUInt32: Call::SetValues;
    fmi3SetInt64: Call::SetValues;
    fmi3SetUInt64: Call::SetValues;
    fmi3SetBoolean: Call::SetValues;
    fmi3SetString: Call::SetValues;
    fmi3SetBinary: Call::SetValues;
    fmi3SetClock: Call::SetValues;
}

#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments)] // the FMI 3.0 signature
pub unsafe extern "C" fn fmi3DoStep(
    c: *mut c_void,
    t: f64,
    h: f64,
    _no_set_prior_state: bool,
    event_handling_needed: *mut bool,
    terminate_simulation: *mut bool,
    early_return: *mut bool,
    last_successful_time: *mut f64,
) -> c_int {
    unsafe {
        ffi::entry(c, Call::DoStep, "DoStep", |i| {
            if event_handling_needed.is_null()
                || terminate_simulation.is_null()
                || early_return.is_null()
                || last_successful_time.is_null()
            {
                return Err(Refusal::Usage(
                    "null output argument (eventHandlingNeeded, terminateSimulation, earlyReturn \
                     or lastSuccessfulTime)"
                        .into(),
                ));
            }
            let r = i.tank.do_step(t, h);
            *event_handling_needed = false;
            *terminate_simulation = false;
            *early_return = false;
            *last_successful_time = i.tank.time();
            r?;
            Ok(OK)
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetFMUState(c: *mut c_void, state: *mut *mut c_void) -> c_int {
    unsafe { ffi::save_state(c, "GetFMUState", state) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetFMUState(c: *mut c_void, state: *mut c_void) -> c_int {
    unsafe { ffi::restore_state(c, "SetFMUState", state) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3FreeFMUState(c: *mut c_void, state: *mut *mut c_void) -> c_int {
    unsafe { ffi::free_state(c, "FreeFMUState", state) }
}

unsupported_functions! {
    fmi3EnterEventMode: "hasEventMode is false";
    fmi3EnterStepMode: "hasEventMode is false: the FMU is in step mode after ExitInitializationMode";
    fmi3GetNumberOfVariableDependencies: "dependencies are declared in the model description only";
    fmi3GetVariableDependencies: "dependencies are declared in the model description only";
    fmi3SerializedFMUStateSize: "canSerializeFMUState is false";
    fmi3SerializeFMUState: "canSerializeFMUState is false";
    fmi3DeserializeFMUState: "canSerializeFMUState is false";
    fmi3GetDirectionalDerivative: "providesDirectionalDerivatives is false";
    fmi3GetAdjointDerivative: "providesAdjointDerivatives is false";
    fmi3EnterConfigurationMode: "the FMU has no structural parameters";
    fmi3ExitConfigurationMode: "the FMU has no structural parameters";
    fmi3GetIntervalDecimal: "the FMU has no clocks";
    fmi3GetIntervalFraction: "the FMU has no clocks";
    fmi3GetShiftDecimal: "the FMU has no clocks";
    fmi3GetShiftFraction: "the FMU has no clocks";
    fmi3SetIntervalDecimal: "the FMU has no clocks";
    fmi3SetIntervalFraction: "the FMU has no clocks";
    fmi3SetShiftDecimal: "the FMU has no clocks";
    fmi3SetShiftFraction: "the FMU has no clocks";
    fmi3EvaluateDiscreteStates: "the FMU has no event mode";
    fmi3UpdateDiscreteStates: "the FMU has no event mode";
    fmi3EnterContinuousTimeMode: "co-simulation only (no model exchange)";
    fmi3CompletedIntegratorStep: "co-simulation only (no model exchange)";
    fmi3SetTime: "co-simulation only (no model exchange)";
    fmi3SetContinuousStates: "co-simulation only (no model exchange)";
    fmi3GetContinuousStateDerivatives: "co-simulation only (no model exchange)";
    fmi3GetEventIndicators: "co-simulation only (no model exchange)";
    fmi3GetContinuousStates: "co-simulation only (no model exchange)";
    fmi3GetNominalsOfContinuousStates: "co-simulation only (no model exchange)";
    fmi3GetNumberOfEventIndicators: "co-simulation only (no model exchange)";
    fmi3GetNumberOfContinuousStates: "co-simulation only (no model exchange)";
    fmi3GetOutputDerivatives: "maxOutputDerivativeOrder is 0";
    fmi3ActivateModelPartition: "scheduled execution is not provided";
}
