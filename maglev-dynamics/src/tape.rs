//! The tape engine: the generator's straight-line programs, evaluated at run time for any
//! geometry file, with no rebuild. Slower than the generated code (an interpreter loop), but
//! it runs exactly the derivation and CSE that the generated code was emitted from, so it is
//! also how a geometry is checked before code is generated for it.

use std::cell::RefCell;

use codegen::expr::Symbol;
use codegen::generate::VehiclePrograms;
use codegen::program::{Instruction, Output, Program};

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

#[derive(Clone, Copy, Debug)]
enum Op {
    Load(u32),
    Constant(f64),
    Add(u32, u32),
    Sub(u32, u32),
    Mul(u32, u32),
    Neg(u32),
}

#[derive(Clone, Debug)]
struct Tape {
    ops: Vec<Op>,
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
        let mut trig = Vec::new();
        let ops = program
            .instructions
            .iter()
            .map(|ins| match *ins {
                Instruction::Input(s) => {
                    if let Symbol::Sin(q) | Symbol::Cos(q) = s {
                        if !trig.contains(&q) {
                            trig.push(q);
                        }
                    }
                    Op::Load(slot(s))
                }
                Instruction::Constant(bits) => Op::Constant(f64::from_bits(bits)),
                Instruction::Add(a, b) => Op::Add(a, b),
                Instruction::Sub(a, b) => Op::Sub(a, b),
                Instruction::Mul(a, b) => Op::Mul(a, b),
                Instruction::Neg(a) => Op::Neg(a),
            })
            .collect();
        Tape { ops, outputs: program.outputs.clone(), trig }
    }

    fn run(&self, inputs: &mut [f64], registers: &mut Vec<f64>) {
        for &q in &self.trig {
            let (s, c) = inputs[q as usize].sin_cos();
            inputs[TRIG + 2 * q as usize] = s;
            inputs[TRIG + 2 * q as usize + 1] = c;
        }
        registers.clear();
        for op in &self.ops {
            let r = &registers[..];
            let v = match *op {
                Op::Load(i) => inputs[i as usize],
                Op::Constant(c) => c,
                Op::Add(a, b) => r[a as usize] + r[b as usize],
                Op::Sub(a, b) => r[a as usize] - r[b as usize],
                Op::Mul(a, b) => r[a as usize] * r[b as usize],
                Op::Neg(a) => -r[a as usize],
            };
            registers.push(v);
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
    scratch: RefCell<(Vec<f64>, Vec<f64>)>,
}

impl TapeDynamics {
    /// Derives the dynamics of `geometry` (fails only if a self-check of the derivation
    /// fails, which would be a bug).
    pub fn new(geometry: &Geometry) -> Result<TapeDynamics, codegen::derive::CheckFailed> {
        let (_, programs) = codegen::generate::programs(geometry)?;
        Ok(Self::from_programs(geometry, &programs))
    }

    /// Wraps programs that were already generated for `geometry`.
    pub fn from_programs(geometry: &Geometry, programs: &VehiclePrograms) -> TapeDynamics {
        TapeDynamics {
            name: geometry.name.clone(),
            points: geometry.points.clone(),
            equations: Tape::new(&programs.equations),
            kinematics: Tape::new(&programs.kinematics),
            scratch: RefCell::new((vec![0.0; FORCES + 3 * geometry.points.len()], Vec::new())),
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
        let (inputs, registers) = &mut *scratch;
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
        let (inputs, registers) = &mut *scratch;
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
