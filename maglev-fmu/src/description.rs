//! The model description (`modelDescription.xml`) of FMI 2.0 and 3.0, written with quick-xml.

use quick_xml::events::{BytesDecl, Event};
use quick_xml::Writer;

use crate::variables::{Causality, Role, Type, Variables};

/// The C identifier of the binary and of its functions' prefix in the archive
/// (`binaries/linux64/maglev.so`).
pub const MODEL_IDENTIFIER: &str = "maglev";

/// What the model description says besides the variables.
pub struct Description<'a> {
    /// The model's name (the scenario file's stem).
    pub model_name: &'a str,
    /// A sentence about the model.
    pub description: &'a str,
    /// The GUID the binary checks at instantiation.
    pub guid: &'a str,
    /// The scenario's duration, the default stop time \[s\].
    pub stop_time: f64,
    /// The default communication step \[s\].
    pub step_size: f64,
    /// Number of event indicators.
    pub event_indicators: usize,
    /// For each derivative and output, the value references it depends on.
    pub dependencies: &'a [(u32, Vec<u32>)],
    /// The plant: Model Exchange beside Co-Simulation, with directional derivatives. Else
    /// Co-Simulation alone, without them (the closed loop). Both get, set and serialise
    /// their state.
    pub model_exchange: bool,
}

/// The base-unit exponents (kg, m, s, A, rad) of each unit the variables use.
const UNITS: [(&str, [i32; 5]); 12] = [
    ("s", [0, 0, 1, 0, 0]),
    ("kg", [1, 0, 0, 0, 0]),
    ("m", [0, 1, 0, 0, 0]),
    ("m/s", [0, 1, -1, 0, 0]),
    ("m/s2", [0, 1, -2, 0, 0]),
    ("rad", [0, 0, 0, 0, 1]),
    ("rad/s", [0, 0, -1, 0, 1]),
    ("rad/s2", [0, 0, -2, 0, 1]),
    ("A", [0, 0, 0, 1, 0]),
    ("A/s", [0, 0, -1, 1, 0]),
    ("V", [1, 2, -3, -1, 0]),
    ("N", [1, 1, -2, 0, 0]),
];

/// A number as the model description writes it: Rust's shortest round-trip form, which XML
/// Schema's `double` reads back to the same bits.
fn number(v: f64) -> String {
    format!("{v:?}")
}

fn causality(c: Causality) -> &'static str {
    match c {
        Causality::Parameter => "parameter",
        Causality::Input => "input",
        Causality::Output => "output",
        Causality::Local => "local",
        Causality::Independent => "independent",
    }
}

type Xml = Writer<Vec<u8>>;

/// `<UnitDefinitions>`, `<LogCategories>` and `<DefaultExperiment>`, alike in both versions.
fn units_categories_experiment(w: &mut Xml, d: &Description) -> std::io::Result<()> {
    w.create_element("UnitDefinitions").write_inner_content(|w| {
        for (name, exponents) in UNITS {
            w.create_element("Unit").with_attribute(("name", name)).write_inner_content(|w| {
                let values: Vec<(String, &str)> = exponents
                    .iter()
                    .zip(["kg", "m", "s", "A", "rad"])
                    .filter(|(e, _)| **e != 0)
                    .map(|(e, base)| (e.to_string(), base))
                    .collect();
                w.create_element("BaseUnit")
                    .with_attributes(values.iter().map(|(e, b)| (*b, e.as_str())))
                    .write_empty()?;
                Ok(())
            })?;
        }
        Ok(())
    })?;
    w.create_element("LogCategories").write_inner_content(|w| {
        for (name, description) in [
            ("logStatusDiscard", "a call the model could not compute at this state"),
            ("logStatusError", "errors: a wrong call, a bad parameter"),
            ("logStatusFatal", "an internal error: the instance cannot go on"),
            ("logAll", "every message"),
        ] {
            w.create_element("Category")
                .with_attributes([("name", name), ("description", description)])
                .write_empty()?;
        }
        Ok(())
    })?;
    let (stop, step) = (number(d.stop_time), number(d.step_size));
    w.create_element("DefaultExperiment")
        .with_attributes([
            ("startTime", "0.0"),
            ("stopTime", stop.as_str()),
            ("stepSize", step.as_str()),
        ])
        .write_empty()?;
    Ok(())
}

/// An output of either model.
fn is_output(r: Role) -> bool {
    matches!(
        r,
        Role::AirGap(_)
            | Role::LateralOffset(_)
            | Role::Current(_)
            | Role::Speed
            | Role::Pose(_)
            | Role::Column(_)
    )
}

/// The FMI 3.0 model description of `variables` (with the time and the event indicators
/// among them, [`Variables::add_fmi3_variables`]).
pub fn fmi3(variables: &Variables, d: &Description) -> Result<String, std::io::Error> {
    let mut w = Writer::new_with_indent(Vec::new(), ' ', 2);
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))?;
    let tool = format!("maglev {}", env!("CARGO_PKG_VERSION"));
    w.create_element("fmiModelDescription")
        .with_attributes([
            ("fmiVersion", "3.0"),
            ("modelName", d.model_name),
            ("instantiationToken", d.guid),
            ("description", d.description),
            ("generationTool", tool.as_str()),
            ("variableNamingConvention", "flat"),
        ])
        .write_inner_content(|w| {
            let plant = if d.model_exchange { "true" } else { "false" };
            let capabilities = [
                ("canGetAndSetFMUState", "true"),
                ("canSerializeFMUState", "true"),
                ("providesDirectionalDerivatives", plant),
                ("providesAdjointDerivatives", plant),
                ("canBeInstantiatedOnlyOncePerProcess", "false"),
                ("needsExecutionTool", "false"),
            ];
            if d.model_exchange {
                w.create_element("ModelExchange")
                    .with_attributes([("modelIdentifier", MODEL_IDENTIFIER)])
                    .with_attributes([("needsCompletedIntegratorStep", "false")])
                    .with_attributes(capabilities)
                    .write_empty()?;
            }
            w.create_element("CoSimulation")
                .with_attributes([("modelIdentifier", MODEL_IDENTIFIER)])
                .with_attributes([
                    ("canHandleVariableCommunicationStepSize", "true"),
                    ("maxOutputDerivativeOrder", "0"),
                    ("hasEventMode", "false"),
                ])
                .with_attributes(capabilities)
                .write_empty()?;
            units_categories_experiment(w, d)?;
            w.create_element("ModelVariables").write_inner_content(|w| {
                for (reference, v) in variables.list.iter().enumerate() {
                    let reference = reference.to_string();
                    let tag = match v.kind {
                        Type::Real => "Float64",
                        Type::Integer => "Int64",
                    };
                    let mut e = w.create_element(tag).with_attributes([
                        ("name", v.name.as_str()),
                        ("valueReference", reference.as_str()),
                        ("description", v.description.as_str()),
                        ("causality", causality(v.causality)),
                    ]);
                    e = match (v.causality, v.role) {
                        (Causality::Parameter, _) => {
                            e.with_attributes([("variability", "fixed"), ("initial", "exact")])
                        }
                        (Causality::Local, Role::State(_)) => e.with_attributes([
                            ("variability", "continuous"),
                            ("initial", "approx"),
                        ]),
                        _ => e.with_attribute(("variability", "continuous")),
                    };
                    let start = v.start.map(|s| match v.kind {
                        Type::Real => number(s),
                        Type::Integer => (s as i64).to_string(),
                    });
                    // FMI 3 names the state by its value reference.
                    let derivative = match v.role {
                        Role::Derivative(i) => {
                            variables.reference_of(Role::State(i)).map(|r| r.to_string())
                        }
                        _ => None,
                    };
                    if let Some(s) = &start {
                        e = e.with_attribute(("start", s.as_str()));
                    }
                    if let Some(d) = &derivative {
                        e = e.with_attribute(("derivative", d.as_str()));
                    }
                    if !v.unit.is_empty() {
                        e = e.with_attribute(("unit", v.unit));
                    }
                    e.write_empty()?;
                }
                Ok(())
            })?;
            w.create_element("ModelStructure").write_inner_content(|w| {
                let unknowns = |w: &mut Xml, tag: &str, of: &dyn Fn(Role) -> bool| {
                    for (r, depends) in d.dependencies {
                        if of(variables.list[*r as usize].role) {
                            let on: Vec<String> = depends.iter().map(|k| k.to_string()).collect();
                            w.create_element(tag)
                                .with_attributes([
                                    ("valueReference", r.to_string().as_str()),
                                    ("dependencies", on.join(" ").as_str()),
                                ])
                                .write_empty()?;
                        }
                    }
                    Ok::<(), std::io::Error>(())
                };
                unknowns(w, "Output", &is_output)?;
                unknowns(w, "ContinuousStateDerivative", &|r| matches!(r, Role::Derivative(_)))?;
                for (r, v) in variables.list.iter().enumerate() {
                    if matches!(v.role, Role::State(_) | Role::Derivative(_)) || is_output(v.role) {
                        w.create_element("InitialUnknown")
                            .with_attribute(("valueReference", r.to_string().as_str()))
                            .write_empty()?;
                    }
                }
                for (r, v) in variables.list.iter().enumerate() {
                    if matches!(v.role, Role::EventIndicator(_)) {
                        w.create_element("EventIndicator")
                            .with_attribute(("valueReference", r.to_string().as_str()))
                            .write_empty()?;
                    }
                }
                Ok(())
            })?;
            Ok(())
        })?;
    let mut text = String::from_utf8(w.into_inner()).expect("the writer writes UTF-8");
    text.push('\n');
    Ok(text)
}

/// The FMI 2.0 model description of `variables`.
pub fn fmi2(variables: &Variables, d: &Description) -> Result<String, std::io::Error> {
    let mut w = Writer::new_with_indent(Vec::new(), ' ', 2);
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))?;
    let indicators = d.event_indicators.to_string();
    let tool = format!("maglev {}", env!("CARGO_PKG_VERSION"));
    w.create_element("fmiModelDescription")
        .with_attributes([
            ("fmiVersion", "2.0"),
            ("modelName", d.model_name),
            ("guid", d.guid),
            ("description", d.description),
            ("generationTool", tool.as_str()),
            ("variableNamingConvention", "flat"),
            ("numberOfEventIndicators", indicators.as_str()),
        ])
        .write_inner_content(|w| {
            let plant = if d.model_exchange { "true" } else { "false" };
            let capabilities = [
                ("canGetAndSetFMUstate", "true"),
                ("canSerializeFMUstate", "true"),
                ("providesDirectionalDerivative", plant),
                ("canBeInstantiatedOnlyOncePerProcess", "false"),
                ("canNotUseMemoryManagementFunctions", "true"),
                ("needsExecutionTool", "false"),
            ];
            if d.model_exchange {
                w.create_element("ModelExchange")
                    .with_attributes([("modelIdentifier", MODEL_IDENTIFIER)])
                    .with_attributes([("completedIntegratorStepNotNeeded", "true")])
                    .with_attributes(capabilities)
                    .write_empty()?;
            }
            // The closed loop steps in multiples of the controller's sample (its stepSize).
            w.create_element("CoSimulation")
                .with_attributes([("modelIdentifier", MODEL_IDENTIFIER)])
                .with_attributes([
                    ("canHandleVariableCommunicationStepSize", "true"),
                    ("canInterpolateInputs", "false"),
                    ("maxOutputDerivativeOrder", "0"),
                ])
                .with_attributes(capabilities)
                .write_empty()?;
            units_categories_experiment(w, d)?;
            w.create_element("ModelVariables").write_inner_content(|w| {
                for (reference, v) in variables.list.iter().enumerate() {
                    let reference = reference.to_string();
                    let mut element = w.create_element("ScalarVariable").with_attributes([
                        ("name", v.name.as_str()),
                        ("valueReference", reference.as_str()),
                        ("description", v.description.as_str()),
                        ("causality", causality(v.causality)),
                    ]);
                    element = match (v.causality, v.role) {
                        (Causality::Parameter, _) => element
                            .with_attributes([("variability", "fixed"), ("initial", "exact")]),
                        (Causality::Local, Role::State(_)) => element.with_attributes([
                            ("variability", "continuous"),
                            ("initial", "approx"),
                        ]),
                        _ => element.with_attribute(("variability", "continuous")),
                    };
                    element.write_inner_content(|w| {
                        let start = v.start.map(|s| match v.kind {
                            Type::Real => number(s),
                            Type::Integer => (s as i64).to_string(),
                        });
                        let derivative = match v.role {
                            Role::Derivative(i) => {
                                variables.reference_of(Role::State(i)).map(|r| (r + 1).to_string())
                            }
                            _ => None,
                        };
                        let tag = match v.kind {
                            Type::Real => "Real",
                            Type::Integer => "Integer",
                        };
                        let mut e = w.create_element(tag);
                        if let Some(d) = &derivative {
                            e = e.with_attribute(("derivative", d.as_str()));
                        }
                        if let Some(s) = &start {
                            e = e.with_attribute(("start", s.as_str()));
                        }
                        if !v.unit.is_empty() {
                            e = e.with_attribute(("unit", v.unit));
                        }
                        e.write_empty()?;
                        Ok(())
                    })?;
                }
                Ok(())
            })?;
            w.create_element("ModelStructure").write_inner_content(|w| {
                let index = |r: u32| (r + 1).to_string();
                let list = |w: &mut Writer<Vec<u8>>, of: &dyn Fn(Role) -> bool| {
                    for (r, depends) in d.dependencies {
                        if of(variables.list[*r as usize].role) {
                            let on: Vec<String> = depends.iter().map(|&k| index(k)).collect();
                            w.create_element("Unknown")
                                .with_attributes([
                                    ("index", index(*r).as_str()),
                                    ("dependencies", on.join(" ").as_str()),
                                ])
                                .write_empty()?;
                        }
                    }
                    Ok::<(), std::io::Error>(())
                };
                w.create_element("Outputs").write_inner_content(|w| list(w, &|r| is_output(r)))?;
                // The schema wants no <Derivatives> where there are none (the closed loop).
                let is_derivative = |r: Role| matches!(r, Role::Derivative(_));
                if variables.list.iter().any(|v| is_derivative(v.role)) {
                    w.create_element("Derivatives")
                        .write_inner_content(|w| list(w, &is_derivative))?;
                }
                // In initialisation mode every state (initial = approx), derivative and output
                // is computed, in the order of the variables.
                w.create_element("InitialUnknowns").write_inner_content(|w| {
                    for (r, v) in variables.list.iter().enumerate() {
                        if matches!(v.role, Role::State(_) | Role::Derivative(_))
                            || is_output(v.role)
                        {
                            w.create_element("Unknown")
                                .with_attribute(("index", index(r as u32).as_str()))
                                .write_empty()?;
                        }
                    }
                    Ok(())
                })?;
                Ok(())
            })?;
            Ok(())
        })?;
    let mut text = String::from_utf8(w.into_inner()).expect("the writer writes UTF-8");
    text.push('\n');
    Ok(text)
}
