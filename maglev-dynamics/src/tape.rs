//! The tape engine: the generator's straight-line programs, evaluated at run time for any
//! geometry file, with no rebuild. Slower than the generated code (an interpreter loop), but
//! it runs exactly the derivation and CSE that the generated code was emitted from, so it is
//! also how a geometry is checked before code is generated for it.

use std::cell::RefCell;

use maglev_cas::Symbol;
use maglev_cas::VehiclePrograms;
use maglev_cas::{Instruction, Output, Program};

use crate::{
    Equations, Geometry, InertialParameters, Point, PointKinematics, State, Vector3,
    VehicleDynamics,
};

/// Slots of the input vector: coordinates, rates, inertial parameters, g0, sin/cos, forces.
const RATES: usize = 6;
const MASS: usize = 12;
const FIRST_MOMENT: usize = 13;
const INERTIA: usize = 16;
const GRAVITY: usize = 22;
const TRIG: usize = 23; // sin q, cos q for q = 0..6
const FORCES: usize = 35;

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
}

fn slot(s: Symbol) -> u32 {
    (match s {
        Symbol::Coordinate(i) => i as usize,
        Symbol::Rate(i) => RATES + i as usize,
        Symbol::Mass => MASS,
        Symbol::FirstMoment(i) => FIRST_MOMENT + i as usize,
        Symbol::Inertia(k) => INERTIA + k as usize,
        Symbol::Gravity => GRAVITY,
        Symbol::Sin(q) => TRIG + 2 * q as usize,
        Symbol::Cos(q) => TRIG + 2 * q as usize + 1,
        Symbol::Force(p, a) => FORCES + 3 * p as usize + a as usize,
        other => panic!("symbol {other} cannot be a tape input"),
    }) as u32
}

impl Tape {
    fn new(program: &Program) -> Tape {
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
                    loads.push((i as u32, slot(s)));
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
        Tape { initial_registers, loads, batches, outputs: program.outputs.clone(), trig }
    }

    /// Runs the tape on `inputs` (sin and cos are filled in first); `registers` must have
    /// come from `initial_registers` (runs write only the other registers).
    fn run(&self, inputs: &mut [f64], registers: &mut [f64]) {
        for &q in &self.trig {
            let (s, c) = crate::trig::sin_cos(inputs[q as usize]);
            inputs[TRIG + 2 * q as usize] = s;
            inputs[TRIG + 2 * q as usize + 1] = c;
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

/// Dynamics of any geometry, derived when constructed and evaluated by interpretation.
#[derive(Debug)]
pub struct TapeDynamics {
    name: String,
    points: Vec<Point>,
    equations: Tape,
    kinematics: Tape,
    /// Inputs, and the registers of the equations and of the kinematics tape.
    scratch: RefCell<(Vec<f64>, Vec<f64>, Vec<f64>)>,
}

impl TapeDynamics {
    /// Derives the dynamics of `geometry` (fails only if a self-check of the derivation
    /// fails, which would be a bug).
    pub fn new(geometry: &Geometry) -> Result<TapeDynamics, maglev_cas::CheckFailed> {
        let (_, programs) = maglev_cas::programs(geometry)?;
        Ok(Self::from_programs(geometry, &programs))
    }

    /// Wraps programs that were already generated for `geometry`.
    pub fn from_programs(geometry: &Geometry, programs: &VehiclePrograms) -> TapeDynamics {
        let equations = Tape::new(&programs.equations);
        let kinematics = Tape::new(&programs.kinematics);
        let scratch = (
            vec![0.0; FORCES + 3 * geometry.points.len()],
            equations.initial_registers.clone(),
            kinematics.initial_registers.clone(),
        );
        TapeDynamics {
            name: geometry.name.clone(),
            points: geometry.points.clone(),
            equations,
            kinematics,
            scratch: RefCell::new(scratch),
        }
    }

    fn load_state(inputs: &mut [f64], state: &State) {
        inputs[..6].copy_from_slice(state.coordinates.as_slice());
        inputs[RATES..RATES + 6].copy_from_slice(state.rates.as_slice());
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
        let mut scratch = self.scratch.borrow_mut();
        let (inputs, registers, _) = &mut *scratch;
        Self::load_state(inputs, state);
        inputs[MASS] = parameters.mass;
        inputs[FIRST_MOMENT..FIRST_MOMENT + 3].copy_from_slice(parameters.first_moment.as_slice());
        for (k, (i, j)) in [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)].into_iter().enumerate()
        {
            inputs[INERTIA + k] = parameters.inertia[(i, j)];
        }
        inputs[GRAVITY] = g0;
        for (p, f) in forces.iter().enumerate() {
            inputs[FORCES + 3 * p..FORCES + 3 * p + 3].copy_from_slice(f.as_slice());
        }
        self.equations.run(inputs, registers);
        for &(o, n) in &self.equations.outputs {
            let v = registers[n as usize];
            match o {
                Output::MassMatrix(i, j) => {
                    out.mass_matrix[(i as usize, j as usize)] = v;
                    out.mass_matrix[(j as usize, i as usize)] = v;
                }
                Output::Gyroscopic(i) => out.gyroscopic[i as usize] = v,
                Output::GeneralizedForce(i) => out.generalized_forces[i as usize] = v,
                _ => {}
            }
        }
    }

    fn point_kinematics(&self, state: &State, out: &mut [PointKinematics]) {
        assert_eq!(out.len(), self.points.len(), "one output per point of the geometry");
        let mut scratch = self.scratch.borrow_mut();
        let (inputs, _, registers) = &mut *scratch;
        Self::load_state(inputs, state);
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
