//! The tape engine: the generator's straight-line programs, evaluated at run time for any
//! geometry file, with no rebuild. Slower than the generated code (an interpreter loop), but
//! it runs exactly the derivation and CSE that the generated code was emitted from, so it is
//! also how a geometry is checked before code is generated for it.

use std::cell::{OnceCell, RefCell};

use maglev_cas::Symbol;
use maglev_cas::VehiclePrograms;
use maglev_cas::{Instruction, Output, Program};

use crate::multibody::check_tree_state;
use crate::{
    EquationPartials, Equations, Geometry, InertialParameters, MultibodyDynamics, Point,
    PointJacobian, PointKinematics, State, TreeEquations, TreeState, Vector3, VehicleDynamics,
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
/// interpreter's loop dispatches once per batch rather than once per operation. Or, where
/// it was compiled (`Runner::Compiled`), the machine code of the same program.
#[derive(Debug)]
struct Tape {
    /// Registers holding the constants (and zeros elsewhere) before a run.
    initial_registers: Vec<f64>,
    /// (register, input slot).
    loads: Vec<(u32, u32)>,
    batches: Vec<Batch>,
    outputs: Vec<(Output, u32)>,
    trig: Vec<u8>,
    layout: Layout,
    /// The program compiled to machine code, run instead of the batches.
    #[cfg(feature = "jit")]
    compiled: Option<crate::jit::Compiled>,
}

/// How a tape runs its program: interpreted, or compiled to machine code at load time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Runner {
    Interpreted,
    Compiled,
}

impl Tape {
    /// The tape of `program`, compiled if `runner` says so (an error only from Cranelift).
    /// Compiled, a tape stores its outputs in its registers (at their instructions' indices,
    /// where [`Tape::run`]'s callers read them), or with `equations` straight into the
    /// column-major M, k and g ([`Tape::run_equations`]).
    fn with_runner(
        program: &Program,
        layout: Layout,
        runner: Runner,
        equations: bool,
    ) -> Result<Tape, String> {
        #[allow(unused_mut)] // without the `jit` feature nothing is compiled
        let mut tape = Tape::new(program, layout);
        if runner == Runner::Compiled {
            #[cfg(feature = "jit")]
            {
                let slot = |s| layout.slot(s);
                let n = layout.n;
                let compiled = if equations {
                    let mut covered = vec![false; n * n];
                    for &(o, _) in &program.outputs {
                        if let Output::MassMatrix(i, j) = o {
                            let (i, j) = (i as usize, j as usize);
                            (covered[j * n + i], covered[i * n + j]) = (true, true);
                        }
                    }
                    let zeros: Vec<(usize, usize)> =
                        (0..n * n).filter(|&k| !covered[k]).map(|k| (0, k)).collect();
                    crate::jit::Compiled::new(
                        program,
                        slot,
                        |o, _| equation_places(o, n).collect(),
                        &zeros,
                    )?
                } else {
                    crate::jit::Compiled::new(program, slot, |_, r| vec![(0, r as usize)], &[])?
                };
                tape.compiled = Some(compiled);
            }
            #[cfg(not(feature = "jit"))]
            return Err(format!(
                "this build has no compiler for the {} (the `jit` feature of maglev-dynamics \
                 is off)",
                if equations { "equations" } else { "kinematics" }
            ));
        }
        Ok(tape)
    }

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
        Tape {
            initial_registers,
            loads,
            batches,
            outputs: program.outputs.clone(),
            trig,
            layout,
            #[cfg(feature = "jit")]
            compiled: None,
        }
    }

    /// Runs the tape on `inputs` (sin and cos are filled in first); `registers` must have
    /// come from `initial_registers` (runs write only the other registers).
    /// Fills the sin and cos slots of `inputs` from its coordinates.
    fn load_trig(&self, inputs: &mut [f64]) {
        // The kernel choice of `sin_cos_all` (the short one for all angles when all are
        // small), so that the results are the generated code's bits, at its cost.
        let small = self.trig.iter().all(|&q| crate::trig::is_small(inputs[q as usize]));
        let trig = self.layout.trig();
        for &q in &self.trig {
            let angle = inputs[q as usize];
            let (s, c) =
                if small { crate::trig::small_sin_cos(angle) } else { crate::trig::sin_cos(angle) };
            inputs[trig + 2 * q as usize] = s;
            inputs[trig + 2 * q as usize + 1] = c;
        }
    }

    /// Runs the equations program into the column-major `mass_matrix` (n x n, every entry
    /// written), `gyroscopic` and `generalized_forces`.
    fn run_equations(
        &self,
        inputs: &mut [f64],
        registers: &mut [f64],
        [mass_matrix, gyroscopic, generalized_forces]: [&mut [f64]; 3],
    ) {
        #[cfg(feature = "jit")]
        if let Some(compiled) = &self.compiled {
            self.load_trig(inputs);
            compiled.run(inputs, [mass_matrix, gyroscopic, generalized_forces]);
            return;
        }
        self.run(inputs, registers);
        // Entries the program does not compute (M between separate branches) are zero.
        mass_matrix.fill(0.0);
        let n = self.layout.n;
        let buffers = [mass_matrix, gyroscopic, generalized_forces];
        for &(o, r) in &self.outputs {
            for (buffer, index) in equation_places(o, n) {
                buffers[buffer][index] = registers[r as usize];
            }
        }
    }

    fn run(&self, inputs: &mut [f64], registers: &mut [f64]) {
        self.load_trig(inputs);
        #[cfg(feature = "jit")]
        if let Some(compiled) = &self.compiled {
            compiled.run(inputs, [registers, &mut [], &mut []]);
            return;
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

/// A derivative tape with the inputs and registers of a run.
type DerivativeTape = (Tape, RefCell<(Vec<f64>, Vec<f64>)>);

/// The two tapes of a geometry with their scratch space: what both tape engines evaluate;
/// and the two derivative tapes, built when first asked for (a run does not need them, and a
/// geometry of many points would wait for them).
#[derive(Debug)]
struct Evaluator {
    runner: Runner,
    layout: Layout,
    point_count: usize,
    equations: Tape,
    kinematics: Tape,
    /// The programs the derivative tapes are built from.
    programs: VehiclePrograms,
    /// The equations and their partial derivatives (`maglev_cas::equation_partials`), with
    /// the inputs and registers of a run.
    partials: OnceCell<DerivativeTape>,
    /// The points' Jacobians (`maglev_cas::kinematics_partials`), with inputs and registers.
    kinematics_partials: OnceCell<DerivativeTape>,
    /// Inputs, and the registers of the equations and of the kinematics tape.
    scratch: RefCell<(Vec<f64>, Vec<f64>, Vec<f64>)>,
}

impl Evaluator {
    fn new(
        programs: &VehiclePrograms,
        coordinate_count: usize,
        point_count: usize,
        runner: Runner,
    ) -> Result<Evaluator, String> {
        let layout = Layout { n: coordinate_count };
        let equations = Tape::with_runner(&programs.equations, layout, runner, true)?;
        let kinematics = Tape::with_runner(&programs.kinematics, layout, runner, false)?;
        let scratch = (
            vec![0.0; layout.forces() + 3 * point_count],
            equations.initial_registers.clone(),
            kinematics.initial_registers.clone(),
        );
        Ok(Evaluator {
            runner,
            layout,
            point_count,
            equations,
            kinematics,
            programs: programs.clone(),
            partials: OnceCell::new(),
            kinematics_partials: OnceCell::new(),
            scratch: RefCell::new(scratch),
        })
    }

    /// A derivative tape of `program` with the inputs and registers to run it, compiled like
    /// the values where they are (and interpreted should Cranelift, which compiled the values,
    /// fail on it).
    fn derivative_tape(&self, program: Program) -> DerivativeTape {
        let tape = Tape::with_runner(&program, self.layout, self.runner, false)
            .unwrap_or_else(|_| Tape::new(&program, self.layout));
        let inputs = vec![0.0; self.layout.forces() + 3 * self.point_count];
        let registers = tape.initial_registers.clone();
        (tape, RefCell::new((inputs, registers)))
    }

    /// Runs the kinematics partials tape into `out` (one Jacobian per point).
    fn point_jacobians(&self, state: (&[f64], &[f64]), out: &mut [PointJacobian]) {
        PointJacobian::check_sizes(out, self.layout.n);
        let (tape, scratch) = self.kinematics_partials.get_or_init(|| {
            let n = self.layout.n;
            self.derivative_tape(maglev_cas::kinematics_partials(&self.programs.kinematics, n))
        });
        let mut scratch = scratch.borrow_mut();
        let (inputs, registers) = &mut *scratch;
        self.load_state(inputs, state.0, state.1);
        tape.run(inputs, registers);
        out.iter_mut().for_each(PointJacobian::zero);
        for &(o, n) in &tape.outputs {
            let v = registers[n as usize];
            match o {
                Output::PositionPartial(p, a, Symbol::Coordinate(k)) => {
                    out[p as usize].position_by_coordinates[(a as usize, k as usize)] = v
                }
                Output::VelocityPartial(p, a, Symbol::Coordinate(k)) => {
                    out[p as usize].velocity_by_coordinates[(a as usize, k as usize)] = v
                }
                Output::VelocityPartial(p, a, Symbol::Rate(k)) => {
                    out[p as usize].velocity_by_rates[(a as usize, k as usize)] = v
                }
                other => panic!("unexpected output {other:?} of the kinematics partials"),
            }
        }
    }

    /// Runs the partials tape into `out` (M zeroed first, as `equations` does, although the
    /// program writes every entry of its upper triangle).
    fn equation_partials(
        &self,
        parameters: &InertialParameters,
        state: (&[f64], &[f64]),
        forces: &[Vector3<f64>],
        g0: f64,
        out: &mut EquationPartials,
    ) {
        out.check_size(self.layout.n, forces.len());
        let (tape, scratch) = self.partials.get_or_init(|| {
            let (n, points) = (self.layout.n, self.point_count);
            self.derivative_tape(maglev_cas::equation_partials(&self.programs.equations, n, points))
        });
        let mut scratch = scratch.borrow_mut();
        let (inputs, registers) = &mut *scratch;
        self.load_equations_inputs(inputs, parameters, state, forces, g0);
        tape.run(inputs, registers);
        out.zero_partials();
        out.equations.mass_matrix.fill(0.0);
        for &(o, n) in &tape.outputs {
            store_partial(out, o, registers[n as usize]);
        }
    }

    fn load_state(&self, inputs: &mut [f64], coordinates: &[f64], rates: &[f64]) {
        let n = self.layout.n;
        // Element by element: `copy_from_slice` of a few numbers is a `memcpy` call.
        for (slot, q) in inputs[..n].iter_mut().zip(coordinates) {
            *slot = *q;
        }
        for (slot, qd) in inputs[self.layout.rates()..self.layout.rates() + n].iter_mut().zip(rates)
        {
            *slot = *qd;
        }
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
        let first_moment = &parameters.first_moment;
        (inputs[h], inputs[h + 1], inputs[h + 2]) =
            (first_moment.x, first_moment.y, first_moment.z);
        for (k, (i, j)) in [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)].into_iter().enumerate()
        {
            inputs[layout.inertia() + k] = parameters.inertia[(i, j)];
        }
        inputs[layout.gravity()] = g0;
        // Element by element: a `copy_from_slice` per point is a `memcpy` call per point.
        let slots = &mut inputs[layout.forces()..layout.forces() + 3 * forces.len()];
        for (slot, f) in slots.chunks_exact_mut(3).zip(forces) {
            (slot[0], slot[1], slot[2]) = (f.x, f.y, f.z);
        }
    }

    /// Runs the equations tape into `out`: M (n x n, column-major, every entry written), k
    /// and g.
    fn equations(
        &self,
        parameters: &InertialParameters,
        state: (&[f64], &[f64]),
        forces: &[Vector3<f64>],
        g0: f64,
        out: [&mut [f64]; 3],
    ) {
        let mut scratch = self.scratch.borrow_mut();
        let (inputs, registers, _) = &mut *scratch;
        self.load_equations_inputs(inputs, parameters, state, forces, g0);
        self.equations.run_equations(inputs, registers, out);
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

/// Where an output of the equations program goes, as (buffer, index) of M (column-major,
/// n x n: both mirrored entries), k and g.
fn equation_places(output: Output, n: usize) -> impl Iterator<Item = (usize, usize)> {
    let places = match output {
        Output::MassMatrix(i, j) => {
            let (i, j) = (i as usize, j as usize);
            [Some((0, j * n + i)), Some((0, i * n + j))]
        }
        Output::Gyroscopic(i) => [Some((1, i as usize)), None],
        Output::GeneralizedForce(i) => [Some((2, i as usize)), None],
        other => panic!("output {other:?} is not of the equations"),
    };
    places.into_iter().flatten()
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
            out.mass_matrix_depends_on[k as usize] = true;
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
        Output::MassMatrix(..) | Output::Gyroscopic(_) | Output::GeneralizedForce(_) => {
            let n = eq.gyroscopic.len();
            let buffers = [
                eq.mass_matrix.as_mut_slice(),
                eq.gyroscopic.as_mut_slice(),
                eq.generalized_forces.as_mut_slice(),
            ];
            for (buffer, index) in equation_places(output, n) {
                buffers[buffer][index] = value;
            }
        }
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
        Ok(Self::with_runner(geometry, Runner::Interpreted)?
            .expect("interpreting needs no compiler"))
    }

    /// Wraps programs that were already generated for `geometry`.
    pub fn from_programs(geometry: &Geometry, programs: &VehiclePrograms) -> TapeDynamics {
        Self::from_programs_with(geometry, programs, Runner::Interpreted)
            .expect("interpreting needs no compiler")
    }

    /// As [`TapeDynamics::new`], with the programs compiled to machine code (Cranelift) rather
    /// than interpreted: the same operations in the same order, so the same bits, at about the
    /// speed of code generated at build time. The derivative programs are compiled when first
    /// used.
    pub fn compiled(geometry: &Geometry) -> Result<TapeDynamics, CompileError> {
        Self::with_runner(geometry, Runner::Compiled)
            .map_err(CompileError::Derivation)?
            .map_err(CompileError::Compiler)
    }

    /// Derives `geometry`'s programs once and prepares them to run as `runner` says (the inner
    /// error is the compiler's), or refuses a geometry with bodies.
    fn with_runner(
        geometry: &Geometry,
        runner: Runner,
    ) -> Result<Result<TapeDynamics, String>, maglev_cas::CheckFailed> {
        if geometry.is_multibody() {
            return Err(maglev_cas::CheckFailed(format!(
                "geometry `{}` has bodies: its tape engine is TreeTape",
                geometry.name()
            )));
        }
        let (_, programs) = maglev_cas::programs(geometry)?;
        Ok(Self::from_programs_with(geometry, &programs, runner))
    }

    fn from_programs_with(
        geometry: &Geometry,
        programs: &VehiclePrograms,
        runner: Runner,
    ) -> Result<TapeDynamics, String> {
        assert!(
            !geometry.is_multibody(),
            "geometry `{}` has bodies: its tape engine is TreeTape",
            geometry.name()
        );
        Ok(TapeDynamics {
            name: geometry.name().to_string(),
            points: geometry.points().to_vec(),
            evaluator: Evaluator::new(programs, 6, geometry.points().len(), runner)?,
        })
    }

    /// Whether the programs run as machine code ([`TapeDynamics::compiled`]).
    pub fn is_compiled(&self) -> bool {
        self.evaluator.runner != Runner::Interpreted
    }
}

/// Why a geometry's programs could not be compiled.
#[derive(Debug, Clone)]
pub enum CompileError {
    /// A self-check of the derivation failed (a bug).
    Derivation(maglev_cas::CheckFailed),
    /// Cranelift could not compile for this machine, or this build has no compiler (the `jit`
    /// feature is off).
    Compiler(String),
}

impl std::fmt::Display for CompileError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CompileError::Derivation(e) => write!(f, "{e}"),
            CompileError::Compiler(e) => write!(f, "compiling the dynamics to machine code: {e}"),
        }
    }
}

impl std::error::Error for CompileError {}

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
        let out = [
            mass_matrix.as_mut_slice(),
            gyroscopic.as_mut_slice(),
            generalized_forces.as_mut_slice(),
        ];
        self.evaluator.equations(parameters, state, forces, g0, out);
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

    fn point_jacobians(&self, state: &State, out: &mut [PointJacobian]) {
        assert_eq!(out.len(), self.points.len(), "one Jacobian per point of the geometry");
        self.evaluator.point_jacobians((state.coordinates.as_slice(), state.rates.as_slice()), out);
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
        Ok(Self::with_runner(geometry, Runner::Interpreted)?
            .expect("interpreting needs no compiler"))
    }

    /// As [`TreeTape::new`], with the programs compiled to machine code (Cranelift) rather
    /// than interpreted: the same bits at about the speed of code generated at build time. The
    /// derivative programs are compiled when first used.
    pub fn compiled(geometry: &Geometry) -> Result<TreeTape, CompileError> {
        Self::with_runner(geometry, Runner::Compiled)
            .map_err(CompileError::Derivation)?
            .map_err(CompileError::Compiler)
    }

    /// Whether the programs run as machine code ([`TreeTape::compiled`]).
    pub fn is_compiled(&self) -> bool {
        self.evaluator.runner != Runner::Interpreted
    }

    fn with_runner(
        geometry: &Geometry,
        runner: Runner,
    ) -> Result<Result<TreeTape, String>, maglev_cas::CheckFailed> {
        let (d, programs) = maglev_cas::programs(geometry)?;
        let n = d.coordinate_count;
        Ok(Evaluator::new(&programs, n, geometry.points().len(), runner).map(|evaluator| {
            TreeTape {
                name: geometry.name().to_string(),
                points: geometry.points().to_vec(),
                point_bodies: (0..geometry.points().len())
                    .map(|p| geometry.point_body(p))
                    .collect(),
                coordinate_count: n,
                evaluator,
            }
        }))
    }

    fn check_state(&self, state: &TreeState) {
        check_tree_state(&self.name, self.coordinate_count, state);
    }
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
        let state = (state.coordinates.as_slice(), state.rates.as_slice());
        let out = [
            mass_matrix.as_mut_slice(),
            gyroscopic.as_mut_slice(),
            generalized_forces.as_mut_slice(),
        ];
        self.evaluator.equations(parameters, state, forces, g0, out);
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

    fn point_jacobians(&self, state: &TreeState, out: &mut [PointJacobian]) {
        self.check_state(state);
        assert_eq!(out.len(), self.points.len(), "one Jacobian per point of the geometry");
        self.evaluator.point_jacobians((state.coordinates.as_slice(), state.rates.as_slice()), out);
    }

    fn exact_partials(&self) -> bool {
        true
    }
}
