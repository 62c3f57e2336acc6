//! `modelDescription.xml` for FMI 2.0.4 (§2.2, §4.3 co-simulation) and FMI 3.0 (§2.4, §4.3),
//! generated from the one [`VariableTable`], and the GUID / instantiation token.

use super::variables::{Causality, UNITS, VariableTable};
use crate::case::Scene;
use std::fmt::Write;

/// The FMU's model identifier: the name of its shared library and of its C entry points'
/// owner (the symbols are not prefixed).
pub const MODEL_IDENTIFIER: &str = "isph_r";

/// The FMI version of an FMU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmiVersion {
    V2,
    V3,
}

impl FmiVersion {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::V2 => "2.0",
            Self::V3 => "3.0",
        }
    }
}

/// The GUID (FMI 2) / instantiation token (FMI 3) of the FMU of `case_text`: a 128-bit
/// FNV-1a hash of the crate version, the FMI version and the packaged case, written as a
/// braced UUID. The library recomputes it at instantiation from resources/case.toml, so a
/// model description that does not belong to its resources is refused.
pub fn guid(version: FmiVersion, case_text: &str) -> String {
    const OFFSET: u128 = 0x6c62272e07bb014262b821756295c58d;
    const PRIME: u128 = 0x0000000001000000000000000000013b;
    let mut h = OFFSET;
    let head = format!(
        "isph-r {} fmi {}\n",
        env!("CARGO_PKG_VERSION"),
        version.as_str()
    );
    for b in head.bytes().chain(case_text.bytes()) {
        h ^= b as u128;
        h = h.wrapping_mul(PRIME);
    }
    let x = format!("{h:032x}");
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &x[0..8],
        &x[8..12],
        &x[12..16],
        &x[16..20],
        &x[20..32]
    )
}

/// Escapes text for an XML attribute value.
fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            '\n' | '\r' | '\t' => o.push(' '),
            c => o.push(c),
        }
    }
    o
}

/// The model description of the FMU of `scene` (whose packaged case text gives `guid`).
pub fn model_description(version: FmiVersion, scene: &Scene, guid: &str) -> String {
    let table = VariableTable::new(scene);
    let mut x = String::new();
    let tool = format!("isph-r {}", env!("CARGO_PKG_VERSION"));
    let desc = esc(&scene.description);
    let name = esc(&scene.name);
    x.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let (token, state_attr) = match version {
        FmiVersion::V2 => ("guid", "canGetAndSetFMUstate"),
        FmiVersion::V3 => ("instantiationToken", "canGetAndSetFMUState"),
    };
    let _ = writeln!(
        x,
        "<fmiModelDescription fmiVersion=\"{}\" modelName=\"{name}\" {token}=\"{guid}\" \
         description=\"{desc}\" generationTool=\"{tool}\" variableNamingConvention=\"flat\">",
        version.as_str()
    );
    let _ = match version {
        FmiVersion::V2 => writeln!(
            x,
            "  <CoSimulation modelIdentifier=\"{MODEL_IDENTIFIER}\" \
             canHandleVariableCommunicationStepSize=\"true\" {state_attr}=\"true\" \
             canSerializeFMUstate=\"false\" canNotUseMemoryManagementFunctions=\"true\" \
             canBeInstantiatedOnlyOncePerProcess=\"false\" canInterpolateInputs=\"false\" \
             providesDirectionalDerivative=\"false\" maxOutputDerivativeOrder=\"0\"/>"
        ),
        FmiVersion::V3 => writeln!(
            x,
            "  <CoSimulation modelIdentifier=\"{MODEL_IDENTIFIER}\" \
             canHandleVariableCommunicationStepSize=\"true\" {state_attr}=\"true\" \
             canSerializeFMUState=\"false\" canBeInstantiatedOnlyOncePerProcess=\"false\" \
             providesDirectionalDerivatives=\"false\" providesAdjointDerivatives=\"false\" \
             hasEventMode=\"false\" providesIntermediateUpdate=\"false\" \
             maxOutputDerivativeOrder=\"0\"/>"
        ),
    };
    x.push_str("  <UnitDefinitions>\n");
    for (unit, [kg, m, s]) in UNITS {
        let mut base = String::new();
        for (k, e) in [("kg", kg), ("m", m), ("s", s)] {
            if e != 0 {
                let _ = write!(base, " {k}=\"{e}\"");
            }
        }
        let _ = writeln!(
            x,
            "    <Unit name=\"{}\"><BaseUnit{base}/></Unit>",
            esc(unit)
        );
    }
    x.push_str("  </UnitDefinitions>\n");
    x.push_str(
        "  <LogCategories>\n    <Category name=\"logStatusError\" description=\"refused calls, \
         invalid arguments and solver failures\"/>\n    <Category name=\"logStatusWarning\" \
         description=\"steps that succeeded with a caveat (a communication step much shorter \
         than the tank's own)\"/>\n    <Category name=\"logEvents\" \
         description=\"initialization, steps and state changes (with debug logging on)\"/>\n  \
         </LogCategories>\n",
    );
    let _ = writeln!(
        x,
        "  <DefaultExperiment startTime=\"0\" stopTime=\"{}\" stepSize=\"{}\"/>",
        scene.time.end, scene.time.dt_max
    );
    x.push_str("  <ModelVariables>\n");
    for (vr, v) in table.variables().iter().enumerate() {
        let initial = match v.causality {
            Causality::Parameter => " initial=\"exact\"",
            Causality::Output => " initial=\"calculated\"",
            _ => "",
        };
        let start = v
            .start
            .map(|s| format!(" start=\"{s}\""))
            .unwrap_or_default();
        let head = format!(
            "name=\"{}\" valueReference=\"{vr}\" description=\"{}\" causality=\"{}\" \
             variability=\"{}\"{initial}",
            esc(&v.name),
            esc(&v.description),
            v.causality.as_str(),
            v.variability()
        );
        let _ = match version {
            FmiVersion::V2 => writeln!(
                x,
                "    <ScalarVariable {head}>\n      <Real unit=\"{}\"{start}/>\n    </ScalarVariable>",
                v.unit
            ),
            FmiVersion::V3 => writeln!(x, "    <Float64 {head} unit=\"{}\"{start}/>", v.unit),
        };
    }
    x.push_str("  </ModelVariables>\n  <ModelStructure>\n");
    let outputs: Vec<usize> = table
        .variables()
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(vr, _)| vr)
        .collect();
    // No output depends directly on an input at the same communication point (an input acts
    // through the next DoStep), so the output dependencies are empty: no algebraic loop when
    // a master feeds the outputs back to the piston.
    match version {
        FmiVersion::V2 => {
            x.push_str("    <Outputs>\n");
            for &vr in &outputs {
                let _ = writeln!(x, "      <Unknown index=\"{}\" dependencies=\"\"/>", vr + 1);
            }
            x.push_str("    </Outputs>\n    <InitialUnknowns>\n");
            for &vr in &outputs {
                let _ = writeln!(x, "      <Unknown index=\"{}\"/>", vr + 1);
            }
            x.push_str("    </InitialUnknowns>\n");
        }
        FmiVersion::V3 => {
            for &vr in &outputs {
                let _ = writeln!(x, "    <Output valueReference=\"{vr}\" dependencies=\"\"/>");
            }
            for &vr in &outputs {
                let _ = writeln!(x, "    <InitialUnknown valueReference=\"{vr}\"/>");
            }
        }
    }
    x.push_str("  </ModelStructure>\n</fmiModelDescription>\n");
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_guid_depends_on_case_and_version() {
        let a = guid(FmiVersion::V2, "name = \"a\"");
        assert_eq!(a.len(), 38);
        assert_eq!(a, guid(FmiVersion::V2, "name = \"a\""));
        assert_ne!(a, guid(FmiVersion::V3, "name = \"a\""));
        assert_ne!(a, guid(FmiVersion::V2, "name = \"b\""));
    }

    #[test]
    fn escapes_attribute_text() {
        assert_eq!(esc("a<b & \"c\""), "a&lt;b &amp; &quot;c&quot;");
    }
}
