//! The tape engine: the generator's straight-line programs, evaluated at run time for any
//! geometry file, with no rebuild. Slower than the generated code (an interpreter loop), but
//! it runs exactly the derivation and CSE that the generated code was emitted from, so it is
//! also how a geometry is checked before code is generated for it.

use std::cell::RefCell;

use maglev_cas::Symbol;
use maglev_cas::VehiclePrograms;
use maglev_cas::{Instruction, Output, Program};

use crate::multibody::check_tree_state;
use crate::{
    DMatrix, DVector, DynamicsError, EquationPartials, Equations, Geometry, InertialParameters,
    MultibodyDynamics, Point, PointKinematics, State, TreeEquations, TreeState, Vector3,
    VehicleDynamics,
};

/// Slots of the input vector of a geometry with `n` coordinates: coordinates, rates,
/// inertial parameters, g0, sin/cos of every coordinate, forces.
#[derive(Clone, Copy, Debug)]
struct Layout {
    n: usize,
}

impl Layout {
    fn rates(self) -> usize {
        self.n
    }
    fn mass(self) -> usize {
        2 * self.n
    }
    fn first_moment(self) -> usize {
        self.mass() + 1
    }
    fn inertia(self) -> usize {
        self.first_moment() + 3
    }
    fn gravity(self) -> usize {
        self.inertia() + 6
    }
    /// sin q, cos q for every coordinate q.
    fn trig(self) -> usize {
        self.gravity() + 1
    }
    fn forces(self) -> usize {
        self.trig() + 2 * self.n
    }

    fn slot(self, s: Symbol) -> u32 {
        (match s {
            Symbol::Coordinate(i) => i as usize,
            Symbol::Rate(i) => self.rates() + i as usize,
            Symbol::Mass => self.mass(),
            Symbol::FirstMoment(i) => self.first_moment() + i as usize,
            Symbol::Inertia(k) => self.inertia() + k as usize,
            Symbol::Gravity => self.gravity(),
            Symbol::Sin(q) => self.trig() + 2 * q as usize,
            Symbol::Cos(q) => self.trig() + 2 * q as usize + 1,
            Symbol::Force(p, a) => self.forces() + 3 * p as usize + a as usize,
            other => panic!("symbol {other} cannot be a tape input"),
        }) as u32
    }
}

/// The arithmetic operations of a tape.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    Add,
    Sub,
    Mul,
    Neg,
}

/// Operations of one kind that do not depend on each other: `[destination, a, b]`
/// register indices (`b` unused for negation).
#[derive(Clone, Debug)]
struct Batch {
    kind: Kind,
    ops: Vec<[u32; 3]>,
}

/// A program prepared for interpretation. Every instruction has its own register;
/// constants are stored in the registers once, inputs are copied in at each run, and the
/// arithmetic runs in batches: by depth in the dependency graph, then by kind, so that the
/// interpreter's loop dispatches once per batch rather than once per operation.
#[derive(Clone, Debug)]
struct Tape {
    /// Registers holding the constants (and zeros elsewhere) before a run.
    initial_registers: Vec<f64>,
    /// (register, input slot).
    loads: Vec<(u32, u32)>,
    batches: Vec<Batch>,
    outputs: Vec<(Output, u32)>,
    trig: Vec<u8>,
    layout: Layout,
}

impl Tape {
    fn new(program: &Program, layout: Layout) -> Tape {
        let n = program.instructions.len();
        let mut trig = Vec::new();
        let mut initial_registers = vec![0.0; n];
        let mut loads = Vec::new();
        let mut depth = vec![0usize; n];
        let mut ops: Vec<(usize, Kind, [u32; 3])> = Vec::new();
        for (i, ins) in program.instructions.iter().enumerate() {
            let (kind, a, b) = match *ins {
                Instruction::Input(s) => {
                    if let Symbol::Sin(q) | Symbol::Cos(q) = s {
                        if !trig.contains(&q) {
                            trig.push(q);
                        }
                    }
                    loads.push((i as u32, layout.slot(s)));
                    continue;
                }
                Instruction::Constant(bits) => {
                    initial_registers[i] = f64::from_bits(bits);
                    continue;
                }
                Instruction::Add(a, b) => (Kind::Add, a, b),
                Instruction::Sub(a, b) => (Kind::Sub, a, b),
                Instruction::Mul(a, b) => (Kind::Mul, a, b),
                Instruction::Neg(a) => (Kind::Neg, a, a),
            };
            depth[i] = 1 + depth[a as usize].max(depth[b as usize]);
            ops.push((depth[i], kind, [i as u32, a, b]));
        }
        // Stable, so that each batch keeps program order.
        ops.sort_by_key(|&(d, kind, _)| (d, kind));
        let mut batches: Vec<Batch> = Vec::new();
        let mut last = None;
        for (d, kind, op) in ops {
            if last != Some((d, kind)) {
                batches.push(Batch { kind, ops: Vec::new() });
                last = Some((d, kind));
            }
            batches.last_mut().expect("just pushed").ops.push(op);
        }
        Tape { initial_registers, loads, batches, outputs: program.outputs.clone(), trig, layout }
    }

    /// Runs the tape in forward-mode differentiation: `registers` get the values as [`run`]
    /// gives them, `tangents` their derivatives along the direction in which `input_tangents`
    /// gives each input's derivative (the sin and cos slots are filled in from the
    /// coordinates'). `tangents` must be zero where `registers` hold constants.
    ///
    /// [`run`]: Tape::run
    fn run_tangent(
        &self,
        inputs: &mut [f64],
        input_tangents: &mut [f64],
        registers: &mut [f64],
        tangents: &mut [f64],
    ) {
        let trig = self.layout.trig();
        for &q in &self.trig {
            let (s, c) = crate::trig::sin_cos(inputs[q as usize]);
            let dq = input_tangents[q as usize];
            inputs[trig + 2 * q as usize] = s;
            inputs[trig + 2 * q as usize + 1] = c;
            input_tangents[trig + 2 * q as usize] = c * dq;
            input_tangents[trig + 2 * q as usize + 1] = -s * dq;
        }
        for &(r, i) in &self.loads {
            registers[r as usize] = inputs[i as usize];
            tangents[r as usize] = input_tangents[i as usize];
        }
        for batch in &self.batches {
            for &[d, a, b] in &batch.ops {
                let (d, a, b) = (d as usize, a as usize, b as usize);
                let (va, vb, ta, tb) = (registers[a], registers[b], tangents[a], tangents[b]);
                (registers[d], tangents[d]) = match batch.kind {
                    Kind::Add => (va + vb, ta + tb),
                    Kind::Sub => (va - vb, ta - tb),
                    Kind::Mul => (va * vb, ta * vb + va * tb),
                    Kind::Neg => (-va, -ta),
                };
            }
        }
    }

    /// Runs the tape on `inputs` (sin and cos are filled in first); `registers` must have
    /// come from `initial_registers` (runs write only the other registers).
    fn run(&self, inputs: &mut [f64], registers: &mut [f64]) {
        for &q in &self.trig {
            let (s, c) = crate::trig::sin_cos(inputs[q as usize]);
            let trig = self.layout.trig();
            inputs[trig + 2 * q as usize] = s;
            inputs[trig + 2 * q as usize + 1] = c;
        }
        for &(r, i) in &self.loads {
            registers[r as usize] = inputs[i as usize];
        }
        for batch in &self.batches {
            match batch.kind {
                Kind::Add => {
                    for &[d, a, b] in &batch.ops {
                        registers[d as usize] = registers[a as usize] + registers[b as usize];
                    }
                }
                Kind::Sub => {
                    for &[d, a, b] in &batch.ops {
                        registers[d as usize] = registers[a as usize] - registers[b as usize];
                    }
                }
                Kind::Mul => {
                    for &[d, a, b] in &batch.ops {
                        registers[d as usize] = registers[a as usize] * registers[b as usize];
                    }
                }
                Kind::Neg => {
                    for &[d, a, _] in &batch.ops {
                        registers[d as usize] = -registers[a as usize];
                    }
                }
            }
        }
    }
}

/// The two tapes of a geometry with their scratch space: what both tape engines evaluate.
#[derive(Debug)]
struct Evaluator {
    layout: Layout,
    equations: Tape,
    kinematics: Tape,
    /// The equations and their partial derivatives (`maglev_cas::equation_partials`).
    partials: Tape,
    /// Inputs, and the registers of the equations and of the kinematics tape.
    scratch: RefCell<(Vec<f64>, Vec<f64>, Vec<f64>)>,
    /// Inputs and registers of the partials tape.
    partials_scratch: RefCell<(Vec<f64>, Vec<f64>)>,
}

impl Evaluator {
    fn new(programs: &VehiclePrograms, coordinate_count: usize, point_count: usize) -> Evaluator {
        let layout = Layout { n: coordinate_count };
        let equations = Tape::new(&programs.equations, layout);
        let kinematics = Tape::new(&programs.kinematics, layout);
        let partials =
            maglev_cas::equation_partials(&programs.equations, coordinate_count, point_count);
        let partials = Tape::new(&partials, layout);
        let inputs = vec![0.0; layout.forces() + 3 * point_count];
        let scratch = (
            inputs.clone(),
            equations.initial_registers.clone(),
            kinematics.initial_registers.clone(),
        );
        let partials_scratch = RefCell::new((inputs, partials.initial_registers.clone()));
        Evaluator {
            layout,
            equations,
            kinematics,
            partials,
            scratch: RefCell::new(scratch),
            partials_scratch,
        }
    }

    /// Runs the partials tape into `out` (M zeroed first where the program does not compute
    /// it: between separate branches of a tree).
    fn equation_partials(
        &self,
        parameters: &InertialParameters,
        state: (&[f64], &[f64]),
        forces: &[Vector3<f64>],
        g0: f64,
        out: &mut EquationPartials,
    ) {
        out.check_size(self.layout.n, forces.len());
        let mut scratch = self.partials_scratch.borrow_mut();
        let (inputs, registers) = &mut *scratch;
        self.load_equations_inputs(inputs, parameters, state, forces, g0);
        self.partials.run(inputs, registers);
        out.zero_partials();
        out.equations.mass_matrix.fill(0.0);
        for &(o, n) in &self.partials.outputs {
            store_partial(out, o, registers[n as usize]);
        }
    }

    fn load_state(&self, inputs: &mut [f64], coordinates: &[f64], rates: &[f64]) {
        let n = self.layout.n;
        inputs[..n].copy_from_slice(coordinates);
        inputs[self.layout.rates()..self.layout.rates() + n].copy_from_slice(rates);
    }

    /// Writes the inputs of the equations tape.
    fn load_equations_inputs(
        &self,
        inputs: &mut [f64],
        parameters: &InertialParameters,
        (coordinates, rates): (&[f64], &[f64]),
        forces: &[Vector3<f64>],
        g0: f64,
    ) {
        let layout = self.layout;
        self.load_state(inputs, coordinates, rates);
        inputs[layout.mass()] = parameters.mass;
        let h = layout.first_moment();
        inputs[h..h + 3].copy_from_slice(parameters.first_moment.as_slice());
        for (k, (i, j)) in [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)].into_iter().enumerate()
        {
            inputs[layout.inertia() + k] = parameters.inertia[(i, j)];
        }
        inputs[layout.gravity()] = g0;
        let start = layout.forces();
        for (p, f) in forces.iter().enumerate() {
            inputs[start + 3 * p..start + 3 * p + 3].copy_from_slice(f.as_slice());
        }
    }

    /// Runs the equations tape; `out(output, value)` receives every output.
    fn equations(
        &self,
        parameters: &InertialParameters,
        state: (&[f64], &[f64]),
        forces: &[Vector3<f64>],
        g0: f64,
        mut out: impl FnMut(Output, f64),
    ) {
        let mut scratch = self.scratch.borrow_mut();
        let (inputs, registers, _) = &mut *scratch;
        self.load_equations_inputs(inputs, parameters, state, forces, g0);
        self.equations.run(inputs, registers);
        for &(o, n) in &self.equations.outputs {
            out(o, registers[n as usize]);
        }
    }

    /// Runs the equations tape once per input in `directions`, differentiating along it:
    /// `out(k, output, tangent)` receives d output / d `directions[k]` of every output.
    fn equations_tangents(
        &self,
        parameters: &InertialParameters,
        state: (&[f64], &[f64]),
        forces: &[Vector3<f64>],
        g0: f64,
        directions: &[Symbol],
        mut out: impl FnMut(usize, Output, f64),
    ) {
        let mut inputs = vec![0.0; self.scratch.borrow().0.len()];
        self.load_equations_inputs(&mut inputs, parameters, state, forces, g0);
        let mut registers = self.equations.initial_registers.clone();
        let mut tangents = vec![0.0; registers.len()];
        let mut input_tangents = vec![0.0; inputs.len()];
        for (k, &direction) in directions.iter().enumerate() {
            input_tangents.fill(0.0);
            input_tangents[self.layout.slot(direction) as usize] = 1.0;
            self.equations.run_tangent(
                &mut inputs,
                &mut input_tangents,
                &mut registers,
                &mut tangents,
            );
            for &(o, n) in &self.equations.outputs {
                out(k, o, tangents[n as usize]);
            }
        }
    }

    /// As [`equations_tangents`](Self::equations_tangents) for the kinematics tape.
    fn kinematics_tangents(
        &self,
        state: (&[f64], &[f64]),
        directions: &[Symbol],
        mut out: impl FnMut(usize, Output, f64),
    ) {
        let mut inputs = vec![0.0; self.scratch.borrow().0.len()];
        self.load_state(&mut inputs, state.0, state.1);
        let mut registers = self.kinematics.initial_registers.clone();
        let mut tangents = vec![0.0; registers.len()];
        let mut input_tangents = vec![0.0; inputs.len()];
        for (k, &direction) in directions.iter().enumerate() {
            input_tangents.fill(0.0);
            input_tangents[self.layout.slot(direction) as usize] = 1.0;
            self.kinematics.run_tangent(
                &mut inputs,
                &mut input_tangents,
                &mut registers,
                &mut tangents,
            );
            for &(o, n) in &self.kinematics.outputs {
                out(k, o, tangents[n as usize]);
            }
        }
    }

    /// Runs the kinematics tape into `out` (one entry per point).
    fn point_kinematics(
        &self,
        (coordinates, rates): (&[f64], &[f64]),
        out: &mut [PointKinematics],
    ) {
        let mut scratch = self.scratch.borrow_mut();
        let (inputs, _, registers) = &mut *scratch;
        self.load_state(inputs, coordinates, rates);
        self.kinematics.run(inputs, registers);
        for &(o, n) in &self.kinematics.outputs {
            let v = registers[n as usize];
            match o {
                Output::Position(p, k) => out[p as usize].position[k as usize] = v,
                Output::Velocity(p, k) => out[p as usize].velocity[k as usize] = v,
                _ => {}
            }
        }
    }
}

/// Writes an output of the equations tape into the matrices of eq. 2 (M mirrored).
fn store(
    mass_matrix: &mut impl std::ops::IndexMut<(usize, usize), Output = f64>,
    gyroscopic: &mut [f64],
    generalized_forces: &mut [f64],
    output: Output,
    value: f64,
) {
    match output {
        Output::MassMatrix(i, j) => {
            mass_matrix[(i as usize, j as usize)] = value;
            mass_matrix[(j as usize, i as usize)] = value;
        }
        Output::Gyroscopic(i) => gyroscopic[i as usize] = value,
        Output::GeneralizedForce(i) => generalized_forces[i as usize] = value,
        _ => {}
    }
}

/// Writes an output of the partials tape into `out` (M and ∂M mirrored).
fn store_partial(out: &mut EquationPartials, output: Output, value: f64) {
    let column = |s: Symbol| match s {
        Symbol::Coordinate(k) | Symbol::Rate(k) => k as usize,
        Symbol::Force(p, a) => 3 * p as usize + a as usize,
        other => panic!("a partial by {other}"),
    };
    let eq = &mut out.equations;
    match output {
        Output::MassMatrixPartial(i, j, Symbol::Coordinate(k)) => {
            let m = &mut out.mass_matrix_by_coordinates[k as usize];
            m[(i as usize, j as usize)] = value;
            m[(j as usize, i as usize)] = value;
        }
        Output::GyroscopicPartial(i, s @ Symbol::Coordinate(_)) => {
            out.gyroscopic_by_coordinates[(i as usize, column(s))] = value
        }
        Output::GyroscopicPartial(i, s @ Symbol::Rate(_)) => {
            out.gyroscopic_by_rates[(i as usize, column(s))] = value
        }
        Output::GeneralizedForcePartial(i, s @ Symbol::Coordinate(_)) => {
            out.generalized_forces_by_coordinates[(i as usize, column(s))] = value
        }
        Output::GeneralizedForcePartial(i, s @ Symbol::Rate(_)) => {
            out.generalized_forces_by_rates[(i as usize, column(s))] = value
        }
        Output::GeneralizedForcePartial(i, s @ Symbol::Force(..)) => {
            out.generalized_forces_by_forces[(i as usize, column(s))] = value
        }
        Output::MassMatrix(..) | Output::Gyroscopic(_) | Output::GeneralizedForce(_) => store(
            &mut eq.mass_matrix,
            eq.gyroscopic.as_mut_slice(),
            eq.generalized_forces.as_mut_slice(),
            output,
            value,
        ),
        // M is free of the rates and forces, k of the forces (the derivation checks it).
        other => panic!("unexpected output {other:?} of the partials program"),
    }
}

/// Dynamics of any single-body geometry, derived when constructed and evaluated by
/// interpretation.
#[derive(Debug)]
pub struct TapeDynamics {
    name: String,
    points: Vec<Point>,
    evaluator: Evaluator,
}

impl TapeDynamics {
    /// Derives the dynamics of `geometry` (fails only if a self-check of the derivation
    /// fails, which would be a bug) or refuses a geometry with bodies (a tree has its own tape
    /// engine, [`TreeTape`]).
    pub fn new(geometry: &Geometry) -> Result<TapeDynamics, maglev_cas::CheckFailed> {
        if geometry.is_multibody() {
            return Err(maglev_cas::CheckFailed(format!(
                "geometry `{}` has bodies: its tape engine is TreeTape",
                geometry.name()
            )));
        }
        let (_, programs) = maglev_cas::programs(geometry)?;
        Ok(Self::from_programs(geometry, &programs))
    }

    /// Wraps programs that were already generated for `geometry`.
    pub fn from_programs(geometry: &Geometry, programs: &VehiclePrograms) -> TapeDynamics {
        assert!(
            !geometry.is_multibody(),
            "geometry `{}` has bodies: its tape engine is TreeTape",
            geometry.name()
        );
        TapeDynamics {
            name: geometry.name().to_string(),
            points: geometry.points().to_vec(),
            evaluator: Evaluator::new(programs, 6, geometry.points().len()),
        }
    }
}

impl VehicleDynamics for TapeDynamics {
    fn name(&self) -> &str {
        &self.name
    }

    fn points(&self) -> &[Point] {
        &self.points
    }

    fn equations(
        &self,
        parameters: &InertialParameters,
        state: &State,
        forces: &[Vector3<f64>],
        g0: f64,
        out: &mut Equations,
    ) {
        assert_eq!(forces.len(), self.points.len(), "one force per point of the geometry");
        let Equations { mass_matrix, gyroscopic, generalized_forces } = out;
        let state = (state.coordinates.as_slice(), state.rates.as_slice());
        self.evaluator.equations(parameters, state, forces, g0, |o, v| {
            store(mass_matrix, gyroscopic.as_mut_slice(), generalized_forces.as_mut_slice(), o, v)
        });
    }

    fn point_kinematics(&self, state: &State, out: &mut [PointKinematics]) {
        assert_eq!(out.len(), self.points.len(), "one output per point of the geometry");
        let state = (state.coordinates.as_slice(), state.rates.as_slice());
        self.evaluator.point_kinematics(state, out);
    }

    fn equation_partials(
        &self,
        parameters: &InertialParameters,
        state: &State,
        forces: &[Vector3<f64>],
        g0: f64,
        out: &mut EquationPartials,
    ) {
        assert_eq!(forces.len(), self.points.len(), "one force per point of the geometry");
        let state = (state.coordinates.as_slice(), state.rates.as_slice());
        self.evaluator.equation_partials(parameters, state, forces, g0, out);
    }

    fn exact_partials(&self) -> bool {
        true
    }
}

/// Dynamics of any geometry with bodies (a tree, 6 + n coordinates): the CAS's derivation for
/// trees, evaluated by interpretation, with no rebuild.
#[derive(Debug)]
pub struct TreeTape {
    name: String,
    points: Vec<Point>,
    point_bodies: Vec<usize>,
    coordinate_count: usize,
    evaluator: Evaluator,
}

impl TreeTape {
    /// Derives the dynamics of `geometry` (fails if the tree has more coordinates than the CAS
    /// numbers, or if a self-check of the derivation fails, which would be a bug).
    pub fn new(geometry: &Geometry) -> Result<TreeTape, maglev_cas::CheckFailed> {
        let (d, programs) = maglev_cas::programs(geometry)?;
        let n = d.coordinate_count;
        Ok(TreeTape {
            name: geometry.name().to_string(),
            points: geometry.points().to_vec(),
            point_bodies: (0..geometry.points().len()).map(|p| geometry.point_body(p)).collect(),
            coordinate_count: n,
            evaluator: Evaluator::new(&programs, n, geometry.points().len()),
        })
    }

    fn check_state(&self, state: &TreeState) {
        check_tree_state(&self.name, self.coordinate_count, state);
    }
}

impl TreeTape {
    /// The equations of motion linearised at a state: the accelerations
    /// Ydd = M^-1 (g - k) and their derivatives with respect to the coordinates, the rates
    /// and the point forces, by forward-mode differentiation of the derivation's programs
    /// (exact to rounding, no step size):
    ///
    /// ```text
    /// dYdd/dx = M^-1 (dg/dx - dk/dx - (dM/dx) Ydd)
    /// ```
    ///
    /// Panics on a state or force list of the wrong size, like
    /// [`MultibodyDynamics::equations`].
    pub fn linearize(
        &self,
        parameters: &InertialParameters,
        state: &TreeState,
        forces: &[Vector3<f64>],
        g0: f64,
    ) -> Result<TreeLinearization, DynamicsError> {
        let n = self.coordinate_count;
        let equations = self.evaluate(parameters, state, forces, g0);
        let accelerations = equations.accelerations()?;
        let cholesky = nalgebra::Cholesky::new(equations.mass_matrix.clone())
            .ok_or(DynamicsError::SingularMassMatrix)?;
        let points = self.points.len();
        let mut directions: Vec<Symbol> = (0..n as u8).map(Symbol::Coordinate).collect();
        directions.extend((0..n as u8).map(Symbol::Rate));
        directions
            .extend((0..points as u16).flat_map(|p| (0..3).map(move |a| Symbol::Force(p, a))));
        // Columns of d(g - k - M Ydd)/dx, one per direction.
        let mut residual = DMatrix::zeros(n, directions.len());
        let view = (state.coordinates.as_slice(), state.rates.as_slice());
        self.evaluator.equations_tangents(parameters, view, forces, g0, &directions, |k, o, t| {
            match o {
                Output::MassMatrix(i, j) => {
                    let (i, j) = (i as usize, j as usize);
                    residual[(i, k)] -= t * accelerations[j];
                    if i != j {
                        residual[(j, k)] -= t * accelerations[i];
                    }
                }
                Output::Gyroscopic(i) => residual[(i as usize, k)] -= t,
                Output::GeneralizedForce(i) => residual[(i as usize, k)] += t,
                _ => {}
            }
        });
        let derivatives = cholesky.solve(&residual);
        Ok(TreeLinearization {
            by_coordinates: derivatives.columns(0, n).into_owned(),
            by_rates: derivatives.columns(n, n).into_owned(),
            by_forces: derivatives.columns(2 * n, 3 * points).into_owned(),
            accelerations,
        })
    }

    /// The derivatives of every point's inertial position and velocity with respect to the
    /// coordinates and rates at `state`, by forward-mode differentiation of the kinematics
    /// program.
    pub fn point_jacobians(&self, state: &TreeState) -> Vec<PointJacobian> {
        self.check_state(state);
        let n = self.coordinate_count;
        let mut directions: Vec<Symbol> = (0..n as u8).map(Symbol::Coordinate).collect();
        directions.extend((0..n as u8).map(Symbol::Rate));
        let mut out = vec![
            PointJacobian {
                position_by_coordinates: DMatrix::zeros(3, n),
                velocity_by_coordinates: DMatrix::zeros(3, n),
                velocity_by_rates: DMatrix::zeros(3, n),
            };
            self.points.len()
        ];
        let view = (state.coordinates.as_slice(), state.rates.as_slice());
        self.evaluator.kinematics_tangents(view, &directions, |k, o, t| match o {
            Output::Position(p, a) if k < n => {
                out[p as usize].position_by_coordinates[(a as usize, k)] = t
            }
            Output::Velocity(p, a) if k < n => {
                out[p as usize].velocity_by_coordinates[(a as usize, k)] = t
            }
            Output::Velocity(p, a) => out[p as usize].velocity_by_rates[(a as usize, k - n)] = t,
            _ => {}
        });
        out
    }
}

/// The accelerations of a tree and their derivatives at one state ([`TreeTape::linearize`]):
/// Ydd(Y + dY, Yd + dYd, F + dF) = Ydd + by_coordinates dY + by_rates dYd + by_forces dF to
/// first order.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeLinearization {
    /// Ydd at the state \[m/s^2, rad/s^2\].
    pub accelerations: DVector<f64>,
    /// dYdd/dY, n x n \[1/s^2\].
    pub by_coordinates: DMatrix<f64>,
    /// dYdd/dYd, n x n \[1/s\].
    pub by_rates: DMatrix<f64>,
    /// dYdd/dF, n x 3P: column 3 p + a for component a of the force on point p, in its body's
    /// axes \[per N\].
    pub by_forces: DMatrix<f64>,
}

/// The derivatives of one point's inertial position and velocity ([`TreeTape::point_jacobians`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PointJacobian {
    /// d position / dY, 3 x n.
    pub position_by_coordinates: DMatrix<f64>,
    /// d velocity / dY, 3 x n \[1/s\].
    pub velocity_by_coordinates: DMatrix<f64>,
    /// d velocity / dYd, 3 x n (equal to d position / dY).
    pub velocity_by_rates: DMatrix<f64>,
}

impl MultibodyDynamics for TreeTape {
    fn name(&self) -> &str {
        &self.name
    }

    fn points(&self) -> &[Point] {
        &self.points
    }

    fn point_bodies(&self) -> &[usize] {
        &self.point_bodies
    }

    fn coordinate_count(&self) -> usize {
        self.coordinate_count
    }

    fn equations(
        &self,
        parameters: &InertialParameters,
        state: &TreeState,
        forces: &[Vector3<f64>],
        g0: f64,
        out: &mut TreeEquations,
    ) {
        self.check_state(state);
        assert_eq!(forces.len(), self.points.len(), "one force per point of the geometry");
        let n = self.coordinate_count;
        assert!(out.mass_matrix.shape() == (n, n), "the equations have {n} coordinates");
        let TreeEquations { mass_matrix, gyroscopic, generalized_forces } = out;
        // Entries the program does not compute (M between separate branches) are zero.
        mass_matrix.fill(0.0);
        let state = (state.coordinates.as_slice(), state.rates.as_slice());
        self.evaluator.equations(parameters, state, forces, g0, |o, v| {
            store(mass_matrix, gyroscopic.as_mut_slice(), generalized_forces.as_mut_slice(), o, v)
        });
    }

    fn point_kinematics(&self, state: &TreeState, out: &mut [PointKinematics]) {
        self.check_state(state);
        assert_eq!(out.len(), self.points.len(), "one output per point of the geometry");
        let state = (state.coordinates.as_slice(), state.rates.as_slice());
        self.evaluator.point_kinematics(state, out);
    }

    fn equation_partials(
        &self,
        parameters: &InertialParameters,
        state: &TreeState,
        forces: &[Vector3<f64>],
        g0: f64,
        out: &mut EquationPartials,
    ) {
        self.check_state(state);
        assert_eq!(forces.len(), self.points.len(), "one force per point of the geometry");
        let state = (state.coordinates.as_slice(), state.rates.as_slice());
        self.evaluator.equation_partials(parameters, state, forces, g0, out);
    }

    fn exact_partials(&self) -> bool {
        true
    }
}
