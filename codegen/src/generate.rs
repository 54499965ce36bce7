//! From a geometry to straight-line programs and Rust source: the generator's front door.

use std::time::{Duration, Instant};

use crate::cse::Builder;
use crate::derive::{derive, CheckFailed, Derivation};
use crate::geometry::Geometry;
use crate::program::{Counts, Output, PointSplit, Program};

/// Which outputs go into a program.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Selection {
    /// Upper triangle of M.
    pub mass_matrix: bool,
    /// k.
    pub gyroscopic: bool,
    /// g.
    pub generalized_forces: bool,
    /// Point positions and velocities.
    pub kinematics: bool,
}

impl Selection {
    /// M, k and g: what `VehicleDynamics::equations` computes.
    pub const EQUATIONS: Selection = Selection {
        mass_matrix: true,
        gyroscopic: true,
        generalized_forces: true,
        kinematics: false,
    };
    /// Point kinematics only: what `VehicleDynamics::point_kinematics` computes.
    pub const KINEMATICS: Selection = Selection {
        mass_matrix: false,
        gyroscopic: false,
        generalized_forces: false,
        kinematics: true,
    };
}

/// Builds one program for the selected outputs of a derivation, with shared subexpressions.
pub fn program(d: &Derivation, selection: Selection) -> Program {
    let mut b = Builder::new(&d.context);
    add_outputs(&mut b, d, selection);
    b.finish()
}

/// Adds the selected outputs, in the order M (upper triangle), k, g, kinematics.
fn add_outputs(b: &mut Builder, d: &Derivation, selection: Selection) {
    if selection.mass_matrix {
        for i in 0..6 {
            for j in i..6 {
                b.output(Output::MassMatrix(i as u8, j as u8), &d.mass_matrix[i][j]);
            }
        }
    }
    if selection.gyroscopic {
        for (i, k) in d.gyroscopic.iter().enumerate() {
            b.output(Output::Gyroscopic(i as u8), k);
        }
    }
    if selection.generalized_forces {
        for (i, g) in d.generalized_forces.iter().enumerate() {
            b.output(Output::GeneralizedForce(i as u8), g);
        }
    }
    if selection.kinematics {
        for (p, (pos, vel)) in d.positions.iter().zip(&d.velocities).enumerate() {
            for k in 0..3 {
                b.output(Output::Position(p as u16, k as u8), &pos[k]);
            }
            for k in 0..3 {
                b.output(Output::Velocity(p as u16, k as u8), &vel[k]);
            }
        }
    }
}

/// The two programs of a vehicle: `equations` (M upper triangle, k, g) and `kinematics`.
#[derive(Clone, Debug)]
pub struct VehiclePrograms {
    /// M (upper triangle), k and g.
    pub equations: Program,
    /// Inertial position and velocity of every point.
    pub kinematics: Program,
}

/// Operation counts after CSE for growing sets of outputs (the comparison with
/// SymPy's Newton-Euler + cse: M + k, then with g, then with the point kinematics).
#[derive(Clone, Copy, Debug)]
pub struct Summary {
    /// M (upper triangle) + k in one program.
    pub mass_and_gyroscopic: Counts,
    /// M + k + g in one program.
    pub equations: Counts,
    /// M + k + g + point kinematics in one program.
    pub everything: Counts,
    /// The point kinematics alone: `point_kinematics` of the generated code. How much of it
    /// `selected_point_kinematics` evaluates for chosen points is [`Generated::point_split`]
    /// ([`PointSplit::cost`]).
    pub kinematics: Counts,
    /// Time to derive, eliminate common subexpressions (with the comparison programs) and
    /// emit.
    pub elapsed: Duration,
}

/// Derives and builds the programs of a geometry.
pub fn programs(geometry: &Geometry) -> Result<(Derivation, VehiclePrograms), CheckFailed> {
    let d = derive(geometry)?;
    let equations = program(&d, Selection::EQUATIONS);
    let kinematics = program(&d, Selection::KINEMATICS);
    Ok((d, VehiclePrograms { equations, kinematics }))
}

/// Counts of the three comparison programs of a derivation.
pub fn counts(d: &Derivation) -> (Counts, Counts, Counts) {
    counts_and_equations(d).0
}

/// The counts of [`counts`] and the equations program, from one builder: outputs are added
/// in the order M, k, g, kinematics, so the programs of M + k and of M + k + g are snapshots
/// of the one for everything (the same programs as built separately).
fn counts_and_equations(d: &Derivation) -> ((Counts, Counts, Counts), Program) {
    let mut b = Builder::new(&d.context);
    let mk = Selection { generalized_forces: false, ..Selection::EQUATIONS };
    add_outputs(&mut b, d, mk);
    let mass_and_gyroscopic = b.snapshot().counts();
    add_outputs(
        &mut b,
        d,
        Selection { mass_matrix: false, gyroscopic: false, ..Selection::EQUATIONS },
    );
    let equations = b.snapshot();
    add_outputs(&mut b, d, Selection::KINEMATICS);
    let everything = b.finish().counts();
    ((mass_and_gyroscopic, equations.counts(), everything), equations)
}

/// Times a closure (used for the summary of `maglev codegen`).
pub fn timed<T>(f: impl FnOnce() -> T) -> (T, Duration) {
    let t = Instant::now();
    let v = f();
    (v, t.elapsed())
}

/// The generator's result for one geometry.
#[derive(Clone, Debug)]
pub struct Generated {
    /// The formatted Rust module.
    pub code: String,
    /// Operation counts and timing.
    pub summary: Summary,
    /// The programs (also evaluated by the tape engine).
    pub programs: VehiclePrograms,
    /// The kinematics program split by point, as `selected_point_kinematics` evaluates it:
    /// the shared prefix and one arm per class of coincident points, with their counts.
    pub point_split: PointSplit,
}

/// Why generation failed.
#[derive(Debug, Clone)]
pub enum GenerateError {
    /// A self-check of the derivation failed.
    Check(CheckFailed),
    /// Emission failed.
    Emit(crate::emit::EmitError),
}

impl std::fmt::Display for GenerateError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GenerateError::Check(e) => e.fmt(f),
            GenerateError::Emit(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for GenerateError {}

/// Derivation, CSE and emission of a geometry (the whole generator, no IO).
pub fn generate(
    geometry: &Geometry,
    options: &crate::emit::EmitOptions,
) -> Result<Generated, GenerateError> {
    let start = Instant::now();
    let d = derive(geometry).map_err(GenerateError::Check)?;
    let ((mass_and_gyroscopic, equations_counts, everything), equations) = counts_and_equations(&d);
    let kinematics = program(&d, Selection::KINEMATICS);
    let point_split = kinematics.split_by_point(geometry.points.len());
    let programs = VehiclePrograms { equations, kinematics };
    let code = crate::emit::emit(geometry, &programs, options).map_err(GenerateError::Emit)?;
    let elapsed = start.elapsed();
    let summary = Summary {
        mass_and_gyroscopic,
        equations: equations_counts,
        everything,
        kinematics: programs.kinematics.counts(),
        elapsed,
    };
    Ok(Generated { code, summary, programs, point_split })
}
