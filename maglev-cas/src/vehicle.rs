//! From a geometry to the straight-line programs of a vehicle: the CAS's front door.

use crate::cse::Builder;
use crate::derive::{derive, CheckFailed, Derivation};
use crate::expr::Symbol;
use crate::program::{Counts, Output, Program};
use maglev_geometry::Geometry;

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
        let n = d.coordinate_count;
        for i in 0..n {
            for j in i..n {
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
pub fn counts_and_equations(d: &Derivation) -> ((Counts, Counts, Counts), Program) {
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

/// The symbols the equations are differentiated by: every coordinate, every rate, then every
/// body-frame force component of every point (point-major).
pub fn state_and_force_symbols(coordinate_count: usize, point_count: usize) -> Vec<Symbol> {
    let mut wrt: Vec<Symbol> = (0..coordinate_count as u8).map(Symbol::Coordinate).collect();
    wrt.extend((0..coordinate_count as u8).map(Symbol::Rate));
    wrt.extend((0..point_count as u16).flat_map(|p| (0..3).map(move |a| Symbol::Force(p, a))));
    wrt
}

/// The equations program (M, k, g) with the partial derivatives of every output with respect
/// to every coordinate, rate and point force component ([`state_and_force_symbols`]), sharing
/// subexpressions with the values ([`with_partials`](crate::with_partials)).
pub fn equation_partials(
    equations: &Program,
    coordinate_count: usize,
    point_count: usize,
) -> Program {
    crate::with_partials(equations, &state_and_force_symbols(coordinate_count, point_count))
}

/// The partial derivatives of every point's position and velocity with respect to every
/// coordinate and rate, from the kinematics program: only the partials are outputs (the
/// values are what the kinematics program computes).
pub fn kinematics_partials(kinematics: &Program, coordinate_count: usize) -> Program {
    let mut program =
        crate::with_partials(kinematics, &state_and_force_symbols(coordinate_count, 0));
    program.outputs.retain(|(o, _)| o.as_partial().is_some());
    crate::cse::finished(program)
}
