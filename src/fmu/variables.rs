//! The one table of the FMU's variables. `modelDescription.xml` (both versions) is generated
//! from it, and every get and set goes through it, so what the FMU declares and what it
//! answers cannot drift apart.
//!
//! Value references are the positions in the table. All variables are 64-bit reals
//! (FMI 2.0.4 `Real`, FMI 3.0 `Float64`).

use crate::case::Scene;

/// Causality (FMI 2.0.4 §2.2.7, FMI 3.0 §2.4.7.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// The simulated time (required by FMI 3.0, allowed by FMI 2.0).
    Independent,
    Input,
    Parameter,
    Output,
}

impl Causality {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Independent => "independent",
            Self::Input => "input",
            Self::Parameter => "parameter",
            Self::Output => "output",
        }
    }
}

/// What a variable is bound to inside the FMU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Binding {
    Time,
    PistonPosition,
    PistonVelocity,
    ParticleSpacing,
    SimulatedTime,
    /// The case's sensor with this index.
    Sensor(usize),
}

/// One variable: name, causality, unit and where it lives.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    pub name: String,
    pub causality: Causality,
    /// SI unit symbol (one of [`UNITS`]).
    pub unit: &'static str,
    pub description: String,
    /// Start value (inputs and parameters; FMI requires one for both).
    pub start: Option<f64>,
    pub binding: Binding,
}

impl Variable {
    /// `continuous` for everything but the parameter, which is `fixed` (set before the
    /// simulation starts, because it decides the particle lattice).
    pub fn variability(&self) -> &'static str {
        match self.causality {
            Causality::Parameter => "fixed",
            _ => "continuous",
        }
    }
}

/// The units the table uses, with their SI base-unit exponents (kg, m, s) for
/// `<UnitDefinitions>`.
pub const UNITS: [(&str, [i32; 3]); 4] = [
    ("m", [0, 1, 0]),
    ("m/s", [0, 1, -1]),
    ("Pa", [1, -1, -2]),
    ("s", [0, 0, 1]),
];

/// The FMU's variables for a scene. The scene must have a wave maker (the FMU drives it).
#[derive(Debug, Clone, PartialEq)]
pub struct VariableTable {
    vars: Vec<Variable>,
}

impl VariableTable {
    pub fn new(scene: &Scene) -> Self {
        let mut vars = vec![
            Variable {
                name: "time".into(),
                causality: Causality::Independent,
                unit: "s",
                description: "simulated time".into(),
                start: None,
                binding: Binding::Time,
            },
            Variable {
                name: "piston_position".into(),
                causality: Causality::Input,
                unit: "m",
                description: "piston displacement from its rest position, positive into the tank; \
                    the command for the communication step that starts now"
                    .into(),
                start: Some(0.0),
                binding: Binding::PistonPosition,
            },
            Variable {
                name: "piston_velocity".into(),
                causality: Causality::Input,
                unit: "m/s",
                description:
                    "piston velocity (optional: once set, the piston moves at it over the \
                    step; never set, the velocity is the slope between the last two positions)"
                        .into(),
                start: Some(0.0),
                binding: Binding::PistonVelocity,
            },
            Variable {
                name: "particle_spacing".into(),
                causality: Causality::Parameter,
                unit: "m",
                description: "initial particle spacing (case particles.spacing)".into(),
                start: Some(scene.particles.spacing),
                binding: Binding::ParticleSpacing,
            },
            Variable {
                name: "simulated_time".into(),
                causality: Causality::Output,
                unit: "s",
                description: "the tank's simulated time at the end of the last step".into(),
                start: None,
                binding: Binding::SimulatedTime,
            },
        ];
        for (k, s) in scene.sensors.iter().enumerate() {
            let sensor = crate::sensors::Sensor::from_spec(s, scene);
            vars.push(Variable {
                name: s.name.clone(),
                causality: Causality::Output,
                unit: sensor.unit(),
                description: format!("{} (case sensor '{}')", sensor.label(), s.name),
                start: None,
                binding: Binding::Sensor(k),
            });
        }
        Self { vars }
    }

    pub fn variables(&self) -> &[Variable] {
        &self.vars
    }

    /// The variable with value reference `vr`, or an error naming the valid range.
    pub fn get(&self, vr: u32) -> Result<&Variable, String> {
        self.vars.get(vr as usize).ok_or_else(|| {
            format!(
                "value reference {vr} does not exist: this FMU's value references are 0 to {}",
                self.vars.len() - 1
            )
        })
    }

    /// The value reference of the variable bound to `b`.
    pub fn vr_of(&self, b: Binding) -> Option<u32> {
        self.vars
            .iter()
            .position(|v| v.binding == b)
            .map(|i| i as u32)
    }
}
