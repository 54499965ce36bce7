//! From a geometry to Rust source: the generator's front door.

use std::time::{Duration, Instant};

use maglev_cas::{
    counts_and_equations, derive, program, CheckFailed, Counts, PointSplit, Selection,
    VehiclePrograms,
};
use maglev_geometry::Geometry;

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

/// The most points of a geometry whose code is generated. The kinematics of every point are
/// emitted as code of their own (about 7.5 kB of Rust a point): 1 024 points make 7.5 MB of
/// Rust that takes the generator a second and 300 MB and the compiler minutes, and 4 096 points
/// 30 MB (6 s and 1.2 GB here). The tape engine runs geometries of any number of points (up to
/// the geometry file's 65 535) without generated code.
pub const MAX_GENERATED_POINTS: usize = 1024;

/// Why generation failed.
#[derive(Debug, Clone)]
pub enum GenerateError {
    /// The geometry has more points than code is generated for ([`MAX_GENERATED_POINTS`]).
    TooManyPoints {
        /// The geometry's points.
        points: usize,
    },
    /// A self-check of the derivation failed.
    Check(CheckFailed),
    /// Emission failed.
    Emit(crate::emit::EmitError),
}

impl std::fmt::Display for GenerateError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GenerateError::TooManyPoints { points } => write!(
                f,
                "{points} points: code is generated for at most {MAX_GENERATED_POINTS} (each point's \
                 kinematics are code of their own, about 7.5 kB of Rust a point); run this \
                 geometry on the tape engine (`--engine tape`, `\"engine\": \"tape\"`), which \
                 takes any number of points"
            ),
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
    if geometry.points().len() > MAX_GENERATED_POINTS {
        return Err(GenerateError::TooManyPoints { points: geometry.points().len() });
    }
    let start = Instant::now();
    let d = derive(geometry).map_err(GenerateError::Check)?;
    let ((mass_and_gyroscopic, equations_counts, everything), equations) = counts_and_equations(&d);
    let kinematics = program(&d, Selection::KINEMATICS);
    let point_split = kinematics.split_by_point(geometry.points().len());
    let programs = VehiclePrograms { equations, kinematics };
    debug_assert_eq!(d.coordinate_count, geometry.coordinate_count());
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
