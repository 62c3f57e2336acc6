//! What the FMI 2 and FMI 3 entry points share: the instance behind the opaque pointer, the
//! host's logger, and [`entry`], the one wrapper every entry point runs in. It refuses a null
//! instance, checks the call against the state machine ([`super::guard`]), catches panics,
//! logs every refusal and failure through the host's logger, passes on a warning the tank left
//! for the host ([`Tank::take_notice`]), and maps the outcome to a status.
//! Below it, the bodies of the functions that the two standards name and lay out differently
//! but define alike ([`get_values`], [`save_state`], …): each standard's module only adapts its
//! signature to them.

use super::guard::{self, Call, State};
use super::tank::{Snapshot, StepFailure, Tank};
use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// Status codes, identical in FMI 2 (`fmi2Status`) and FMI 3 (`fmi3Status`).
pub const OK: c_int = 0;
pub const WARNING: c_int = 1;
pub const ERROR: c_int = 3;

/// FMI 2.0.4 `fmi2CallbackLogger` (variadic: the message is a printf format).
pub type Fmi2Logger =
    unsafe extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char, ...);
/// FMI 3.0 `fmi3LogMessageCallback`.
pub type Fmi3Logger = unsafe extern "C" fn(*mut c_void, c_int, *const c_char, *const c_char);

/// The host's logger.
pub enum Logger {
    Fmi2 {
        cb: Option<Fmi2Logger>,
        env: *mut c_void,
        name: CString,
    },
    Fmi3 {
        cb: Option<Fmi3Logger>,
        env: *mut c_void,
    },
}

impl Logger {
    /// Sends `msg` with `status` in `category` to the host (nothing when it gave no logger).
    pub fn log(&self, status: c_int, category: &str, msg: &str) {
        let msg = CString::new(msg.replace('\0', " ")).expect("no NUL left");
        let category = CString::new(category).expect("category names have no NUL");
        // SAFETY: the callbacks and their environment were given by the host for this
        // instance's lifetime (FMI 2.0.4 §2.1.5, FMI 3.0 §2.3.1); the strings outlive the call.
        unsafe {
            match self {
                Logger::Fmi2 {
                    cb: Some(cb),
                    env,
                    name,
                } => {
                    // the message goes through "%s", so a '%' in it is not a format directive
                    cb(
                        *env,
                        name.as_ptr(),
                        status,
                        category.as_ptr(),
                        c"%s".as_ptr(),
                        msg.as_ptr(),
                    );
                }
                Logger::Fmi3 { cb: Some(cb), env } => {
                    cb(*env, status, category.as_ptr(), msg.as_ptr());
                }
                _ => {}
            }
        }
    }
}

/// An FMU instance: what the opaque `fmi2Component` / `fmi3Instance` points to.
pub struct Instance {
    pub state: State,
    pub tank: Tank,
    pub logger: Logger,
    pub logging_on: bool,
    /// `fmi2` or `fmi3`: the prefix of the function names in messages.
    pub prefix: &'static str,
}

impl Instance {
    pub fn error(&self, msg: &str) {
        self.logger.log(ERROR, "logStatusError", msg);
    }
    /// A warning: the call succeeded, but the host should know something about its result.
    /// Sent whether or not debug logging is on, like errors.
    pub fn warning(&self, msg: &str) {
        self.logger.log(WARNING, "logStatusWarning", msg);
    }
    pub fn event(&self, msg: &str) {
        if self.logging_on {
            self.logger.log(OK, "logEvents", msg);
        }
    }
}

/// How an entry point's work ended, other than with a status.
pub enum Refusal {
    /// A call the FMU refuses (bad arguments, a value that cannot be set): nothing changed,
    /// the state stays.
    Usage(String),
    /// The work failed part-way (the solver): the instance goes to the error state.
    Failed(String),
}

impl From<StepFailure> for Refusal {
    fn from(e: StepFailure) -> Self {
        match e {
            StepFailure::Usage(m) => Refusal::Usage(m),
            StepFailure::Failed(m) => Refusal::Failed(m),
        }
    }
}

/// Runs `work` for the instance `c` as the FMI function `name`, after checking `call`
/// against the state machine; on success the state moves as [`guard::after`] says.
///
/// # Safety
/// `c` is null or a pointer this library returned from an instantiate function and that
/// has not been freed.
pub unsafe fn entry(
    c: *mut c_void,
    call: Call,
    name: &str,
    work: impl FnOnce(&mut Instance) -> Result<c_int, Refusal>,
) -> c_int {
    if c.is_null() {
        eprintln!("isph-r FMU: {name} called with a null instance pointer");
        return ERROR;
    }
    // SAFETY: the caller's contract.
    let inst = unsafe { &mut *(c as *mut Instance) };
    let prefix = inst.prefix;
    if let Err(e) = guard::check(inst.state, call) {
        inst.error(&format!("{prefix}{name}: {e}"));
        return ERROR;
    }
    let outcome = catch_unwind(AssertUnwindSafe(|| work(&mut *inst)));
    match outcome {
        Ok(Ok(status)) => {
            inst.state = guard::after(inst.state, call);
            if let Some(m) = inst.tank.take_notice() {
                inst.warning(&format!("{prefix}{name}: {m}"));
            }
            status
        }
        Ok(Err(Refusal::Usage(msg))) => {
            inst.error(&format!("{prefix}{name}: {msg}"));
            ERROR
        }
        Ok(Err(Refusal::Failed(msg))) => {
            inst.state = State::Error;
            inst.error(&format!(
                "{prefix}{name}: {msg}; the FMU is now in the error state (reset it, or restore a saved FMU state)"
            ));
            ERROR
        }
        Err(panic) => {
            inst.state = State::Error;
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "(no message)".into());
            inst.error(&format!(
                "{prefix}{name}: internal error (a bug in isph-r, please report it): {what}; \
                 the FMU is now in the error state"
            ));
            ERROR
        }
    }
}

/// Exports, for each `name: why`, a function that refuses with [`unsupported`] (one the
/// FMU's capability flags say it does not provide). It reads only the instance argument.
macro_rules! unsupported_functions {
    ($($name:ident: $why:literal;)*) => {$(
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(c: *mut c_void) -> c_int {
            unsafe { ffi::unsupported(c, &stringify!($name)[4..], $why) }
        }
    )*};
}
pub(super) use unsupported_functions;

/// Refuses a function this FMU does not provide (its capability flags say so).
///
/// # Safety
/// As [`entry`].
pub unsafe fn unsupported(c: *mut c_void, name: &str, why: &str) -> c_int {
    if c.is_null() {
        eprintln!("isph-r FMU: {name} called with a null instance pointer");
        return ERROR;
    }
    // SAFETY: the caller's contract.
    let inst = unsafe { &*(c as *const Instance) };
    inst.error(&format!(
        "{}{name} is not supported by this FMU: {why}",
        inst.prefix
    ));
    ERROR
}

/// A C string argument, or None for a null pointer or text that is not UTF-8.
///
/// # Safety
/// `p` is null or points to a NUL-terminated string.
pub unsafe fn text(p: *const c_char) -> Option<String> {
    if p.is_null() {
        return None;
    }
    // SAFETY: the caller's contract.
    unsafe { CStr::from_ptr(p) }
        .to_str()
        .ok()
        .map(str::to_owned)
}

/// The slices behind an (array pointer, length) pair; None for a null pointer with n > 0.
///
/// # Safety
/// `p` is null or points to `n` valid elements.
pub unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        return Some(&[]);
    }
    if p.is_null() {
        return None;
    }
    // SAFETY: the caller's contract.
    Some(unsafe { std::slice::from_raw_parts(p, n) })
}

/// As [`slice`], mutable.
///
/// # Safety
/// `p` is null or points to `n` valid, writable elements.
pub unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        return Some(&mut []);
    }
    if p.is_null() {
        return None;
    }
    // SAFETY: the caller's contract.
    Some(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// Builds the tank of an FMU unpacked at `resources` and checks that `token` (GUID /
/// instantiation token) belongs to its case.
pub fn load_tank(
    version: super::description::FmiVersion,
    resources: &std::path::Path,
    token: Option<&str>,
) -> Result<Tank, String> {
    let path = resources.join("case.toml");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| format!("cannot read the FMU's case {}: {e}", path.display()))?;
    let want = super::description::guid(version, &text);
    match token {
        Some(t) if t == want => {}
        Some(t) => {
            return Err(format!(
                "the {} {t} does not match this FMU's case (expected {want}): the model \
                 description and resources/case.toml come from different FMUs",
                match version {
                    super::description::FmiVersion::V2 => "GUID",
                    super::description::FmiVersion::V3 => "instantiation token",
                }
            ));
        }
        None => return Err("no GUID / instantiation token was given".into()),
    }
    Tank::new(text, resources.to_path_buf())
}

/// Frees an instance (`fmi2FreeInstance`, `fmi3FreeInstance`).
///
/// # Safety
/// `c` is null or came from an instantiate function of this library and is freed once.
pub unsafe fn free_instance(c: *mut c_void) {
    if c.is_null() {
        return;
    }
    // SAFETY: the caller's contract.
    let _ = catch_unwind(|| drop(unsafe { Box::from_raw(c as *mut Instance) }));
}

/// `SetDebugLogging`.
///
/// # Safety
/// As [`entry`].
pub unsafe fn set_debug_logging(c: *mut c_void, on: bool) -> c_int {
    unsafe {
        entry(c, Call::SetDebugLogging, "SetDebugLogging", |i| {
            i.logging_on = on;
            Ok(OK)
        })
    }
}

/// The call that gives the start time (`fmi2SetupExperiment`, `fmi3EnterInitializationMode`).
///
/// # Safety
/// As [`entry`].
pub unsafe fn set_start_time(c: *mut c_void, call: Call, name: &str, start: f64) -> c_int {
    unsafe {
        entry(c, call, name, |i| {
            i.tank.set_start_time(start).map_err(Refusal::Usage)?;
            Ok(OK)
        })
    }
}

/// `ExitInitializationMode`: builds the tank; `event` is logged.
///
/// # Safety
/// As [`entry`].
pub unsafe fn exit_initialization(c: *mut c_void, event: &str) -> c_int {
    unsafe {
        entry(
            c,
            Call::ExitInitializationMode,
            "ExitInitializationMode",
            |i| {
                i.tank.ensure_run().map_err(Refusal::Usage)?;
                i.event(event);
                Ok(OK)
            },
        )
    }
}

/// `Terminate`: nothing to release before `FreeInstance`.
///
/// # Safety
/// As [`entry`].
pub unsafe fn terminate(c: *mut c_void) -> c_int {
    unsafe { entry(c, Call::Terminate, "Terminate", |_| Ok(OK)) }
}

/// `Reset`: back to the instantiated state, the tank rebuilt on the next initialisation.
///
/// # Safety
/// As [`entry`].
pub unsafe fn reset(c: *mut c_void) -> c_int {
    unsafe {
        entry(c, Call::Reset, "Reset", |i| {
            i.tank.reset();
            Ok(OK)
        })
    }
}

/// The value-reference and value arrays of a get or set, checked: FMI 3 passes the number
/// of values separately (FMI 2 has one count for both), which for scalar variables must
/// equal the number of references.
fn counts(nvr: usize, n_values: usize) -> Result<(), Refusal> {
    if nvr == n_values {
        Ok(())
    } else {
        Err(Refusal::Usage(format!(
            "{nvr} value references but nValues = {n_values}: every variable of this FMU is a scalar, so they must be equal"
        )))
    }
}

fn null_arrays(nvr: usize) -> Refusal {
    Refusal::Usage(format!(
        "null value-reference or value array for {nvr} values"
    ))
}

/// The getter of the FMU's one variable type (`fmi2GetReal`, `fmi3GetFloat64`).
///
/// # Safety
/// As [`entry`]; `vr` and `values` are null or point to `nvr` elements.
pub unsafe fn get_values(
    c: *mut c_void,
    name: &str,
    vr: *const u32,
    nvr: usize,
    values: *mut f64,
    n_values: usize,
) -> c_int {
    unsafe {
        entry(c, Call::GetValues, name, |i| {
            counts(nvr, n_values)?;
            let (Some(vrs), Some(out)) = (slice(vr, nvr), slice_mut(values, nvr)) else {
                return Err(null_arrays(nvr));
            };
            i.tank.get(vrs, out).map_err(Refusal::Usage)?;
            Ok(OK)
        })
    }
}

/// The setter of the FMU's one variable type (`fmi2SetReal`, `fmi3SetFloat64`).
///
/// # Safety
/// As [`get_values`].
pub unsafe fn set_values(
    c: *mut c_void,
    name: &str,
    vr: *const u32,
    nvr: usize,
    values: *const f64,
    n_values: usize,
) -> c_int {
    unsafe {
        entry(c, Call::SetValues, name, |i| {
            counts(nvr, n_values)?;
            let (Some(vrs), Some(vals)) = (slice(vr, nvr), slice(values, nvr)) else {
                return Err(null_arrays(nvr));
            };
            i.tank.set(i.state, vrs, vals).map_err(Refusal::Usage)?;
            Ok(OK)
        })
    }
}

/// A getter or setter of a type this FMU has no variable of (`what`): zero values is fine,
/// any value reference is an error. `ours` is the standard's name of the one type the FMU
/// has (`Real` in FMI 2, `Float64` in FMI 3).
///
/// # Safety
/// As [`entry`].
pub unsafe fn no_values(
    c: *mut c_void,
    call: Call,
    name: &str,
    nvr: usize,
    what: &str,
    ours: &str,
) -> c_int {
    unsafe {
        entry(c, call, name, |_| {
            if nvr == 0 {
                Ok(OK)
            } else {
                Err(Refusal::Usage(format!(
                    "this FMU has no {what} variables (all its variables are {ours})"
                )))
            }
        })
    }
}

/// `GetFMUstate` / `GetFMUState`: saves the instance's state into `*slot` (in place when it
/// already holds one of ours).
///
/// # Safety
/// As [`entry`]; `slot` is null or valid, and `*slot` null or a state this library returned.
pub unsafe fn save_state(c: *mut c_void, name: &str, slot: *mut *mut c_void) -> c_int {
    unsafe {
        entry(c, Call::GetState, name, |i| {
            if slot.is_null() {
                return Err(Refusal::Usage(format!(
                    "null {} pointer",
                    &name["Get".len()..]
                )));
            }
            let snap = i.tank.save().map_err(Refusal::Usage)?;
            if (*slot).is_null() {
                *slot = Box::into_raw(Box::new(snap)) as *mut c_void;
            } else {
                *(*slot as *mut Snapshot) = snap;
            }
            i.event("FMU state saved");
            Ok(OK)
        })
    }
}

/// `SetFMUstate` / `SetFMUState`: restores a state saved by [`save_state`].
///
/// # Safety
/// As [`entry`]; `state` is null or a state this library returned and has not freed.
pub unsafe fn restore_state(c: *mut c_void, name: &str, state: *mut c_void) -> c_int {
    unsafe {
        entry(c, Call::SetState, name, |i| {
            if state.is_null() {
                return Err(Refusal::Usage("null FMU state".into()));
            }
            let snap = &*(state as *const Snapshot);
            i.tank.restore(snap).map_err(Refusal::Usage)?;
            i.event(&format!("FMU state restored (t = {} s)", i.tank.time()));
            Ok(OK)
        })
    }
}

/// `FreeFMUstate` / `FreeFMUState`: frees a saved state and nulls the slot.
///
/// # Safety
/// As [`entry`]; `slot` is null or valid, and `*slot` null or a state this library returned.
pub unsafe fn free_state(c: *mut c_void, name: &str, slot: *mut *mut c_void) -> c_int {
    unsafe {
        entry(c, Call::FreeState, name, |_| {
            if !slot.is_null() && !(*slot).is_null() {
                drop(Box::from_raw(*slot as *mut Snapshot));
                *slot = std::ptr::null_mut();
            }
            Ok(OK)
        })
    }
}
