//! The wave tank as a co-simulation FMU, FMI 2.0 (FMI 2.0.4, Modelica Association 2022) and
//! FMI 3.0 (FMI 3.0, Modelica Association 2022), from one library and one variable table.
//!
//! * [`variables`] — the one table of variables (inputs `piston_position`, `piston_velocity`;
//!   parameter `particle_spacing`; outputs `simulated_time` and one per case sensor);
//! * [`description`] — `modelDescription.xml` for either version, generated from the table;
//! * [`guard`] — the state machine every entry point checks;
//! * [`tank`] — the FMU's work without FFI: the case, the values, the communication step,
//!   the saved states (and how the piston input is interpreted);
//! * `ffi`, `fmi2`, `fmi3` — the exported C functions (`fmi2*`, `fmi3*`), which catch panics
//!   and report every refusal through the host's logger as an error status;
//! * [`package`] and `zip` — the `.fmu` archive (`isph-r fmu`).
//!
//! The physics core knows nothing of this: the FMU drives a [`crate::Simulation`] through its
//! public surface (`step_towards`, `set_piston_motion`, the sensors, `save_state`).

pub mod description;
mod ffi;
pub mod fmi2;
pub mod fmi3;
pub mod guard;
pub mod package;
pub mod tank;
pub mod variables;
mod zip;

pub use description::{FmiVersion, MODEL_IDENTIFIER};
pub use package::write_fmu;
