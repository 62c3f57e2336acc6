//! The FMI state machine, as one table used by every entry point of both versions.
//!
//! FMI 2.0.4 §4.2.4 (co-simulation): instantiated → initialization mode → slave initialized
//! (step mode) → terminated, with error and fatal. FMI 3.0 §4.2 (co-simulation without event
//! mode): instantiated → initialization mode → step mode → terminated, the same shape. This FMU
//! steps synchronously, so the step-in-progress / step-failed / step-canceled sub-states of
//! FMI 2 never arise.
//!
//! [`check`] says whether a call is allowed in a state; [`after`] gives the state a successful
//! call leads to; [`may_set`] says whether a variable may be set in a state. A refused call
//! changes nothing, and the FMU stays in its state (the refusal is reported as an error status
//! with a logged message naming the call, the state and the states that allow it).

use super::variables::Causality;
use std::fmt;

/// Where an instance is in its life.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    Instantiated,
    InitializationMode,
    StepMode,
    Terminated,
    /// A step failed (the solver's error was logged): only reset, free, getting values for
    /// diagnosis and restoring a saved FMU state are allowed.
    Error,
}

impl fmt::Display for State {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Instantiated => "instantiated",
            Self::InitializationMode => "initialization mode",
            Self::StepMode => "step mode",
            Self::Terminated => "terminated",
            Self::Error => "error",
        })
    }
}

/// The FMI calls that depend on the state (named after their FMI 2 / FMI 3 functions).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Call {
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    DoStep,
    Terminate,
    Reset,
    GetValues,
    SetValues,
    GetState,
    SetState,
    FreeState,
    SetDebugLogging,
    FreeInstance,
}

impl fmt::Display for Call {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::SetupExperiment => "SetupExperiment",
            Self::EnterInitializationMode => "EnterInitializationMode",
            Self::ExitInitializationMode => "ExitInitializationMode",
            Self::DoStep => "DoStep",
            Self::Terminate => "Terminate",
            Self::Reset => "Reset",
            Self::GetValues => "Get (values)",
            Self::SetValues => "Set (values)",
            Self::GetState => "GetFMUState",
            Self::SetState => "SetFMUState",
            Self::FreeState => "FreeFMUState",
            Self::SetDebugLogging => "SetDebugLogging",
            Self::FreeInstance => "FreeInstance",
        })
    }
}

use State::*;
const ALL: &[State] = &[
    Instantiated,
    InitializationMode,
    StepMode,
    Terminated,
    Error,
];

/// The states in which `call` is allowed: the table.
pub fn allowed_in(call: Call) -> &'static [State] {
    match call {
        Call::SetupExperiment | Call::EnterInitializationMode => &[Instantiated],
        Call::ExitInitializationMode => &[InitializationMode],
        Call::DoStep => &[StepMode],
        Call::Terminate => &[StepMode, Error],
        Call::GetValues => &[InitializationMode, StepMode, Terminated, Error],
        Call::SetValues => &[Instantiated, InitializationMode, StepMode],
        // a state exists once the tank is built, at the end of initialization
        Call::GetState => &[StepMode],
        Call::SetState => &[StepMode, Terminated, Error],
        Call::FreeState | Call::SetDebugLogging | Call::Reset | Call::FreeInstance => ALL,
    }
}

/// Whether `call` is allowed in `state`; the error names both and what would be allowed.
pub fn check(state: State, call: Call) -> Result<(), String> {
    let ok = allowed_in(call);
    if ok.contains(&state) {
        return Ok(());
    }
    let names: Vec<String> = ok.iter().map(|s| s.to_string()).collect();
    Err(format!(
        "{call} is not allowed in state '{state}'; it is allowed in: {}",
        names.join(", ")
    ))
}

/// The state after a successful `call` made in `state`.
pub fn after(state: State, call: Call) -> State {
    match call {
        Call::EnterInitializationMode => InitializationMode,
        Call::ExitInitializationMode => StepMode,
        Call::Terminate => Terminated,
        Call::Reset => Instantiated,
        // a restored state is a stepping state again
        Call::SetState => StepMode,
        _ => state,
    }
}

/// Whether a variable of `causality` may be set in `state` (FMI 2.0.4 §4.2.4 table,
/// FMI 3.0 §2.4.7.4): inputs in every state that allows setting, the (fixed) parameter only
/// before the end of initialization, never an output or the time.
pub fn may_set(state: State, causality: Causality) -> Result<(), String> {
    match causality {
        Causality::Input => Ok(()),
        Causality::Parameter if matches!(state, Instantiated | InitializationMode) => Ok(()),
        Causality::Parameter => Err(format!(
            "is a fixed parameter: it can be set only before ExitInitializationMode (the state is '{state}')"
        )),
        Causality::Output | Causality::Independent => Err(format!(
            "is {} and cannot be set; only the inputs (and, before the end of initialization, the parameters) can",
            if causality == Causality::Output {
                "an output"
            } else {
                "the independent variable"
            }
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_life_of_an_instance() {
        let mut s = Instantiated;
        for c in [
            Call::SetValues,
            Call::EnterInitializationMode,
            Call::SetValues,
            Call::ExitInitializationMode,
            Call::DoStep,
            Call::GetValues,
            Call::Terminate,
            Call::Reset,
        ] {
            check(s, c).unwrap();
            s = after(s, c);
        }
        assert_eq!(s, Instantiated);
    }

    #[test]
    fn out_of_order_calls_are_refused_with_what_is_allowed() {
        let e = check(Instantiated, Call::DoStep).unwrap_err();
        assert!(e.contains("DoStep") && e.contains("instantiated") && e.contains("step mode"));
        assert!(check(Terminated, Call::DoStep).is_err());
        assert!(check(StepMode, Call::EnterInitializationMode).is_err());
        assert!(check(Error, Call::DoStep).is_err());
        assert!(check(Error, Call::Reset).is_ok());
        assert!(may_set(StepMode, Causality::Parameter).is_err());
        assert!(may_set(InitializationMode, Causality::Parameter).is_ok());
        assert!(may_set(StepMode, Causality::Output).is_err());
        assert!(may_set(StepMode, Causality::Input).is_ok());
    }
}
