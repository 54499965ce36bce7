//! Straight-line programs: what common-subexpression elimination produces and what is
//! emitted as Rust or evaluated as a tape.

use crate::expr::Symbol;

/// One instruction. Operands are indices of earlier instructions.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
pub enum Instruction {
    /// An input symbol (never [`Symbol::Aux`]); `Sin(i)`/`Cos(i)` are evaluated from
    /// coordinate `i` and counted as trigonometric calls.
    Input(Symbol),
    /// A constant, as `f64` bits (so that instructions can be hashed).
    Constant(u64),
    /// a + b.
    Add(u32, u32),
    /// a - b.
    Sub(u32, u32),
    /// a * b.
    Mul(u32, u32),
    /// -a.
    Neg(u32),
}

/// What an output of a program means.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug, PartialOrd, Ord)]
pub enum Output {
    /// M\[i\]\[j\] (emitted for i <= j and mirrored).
    MassMatrix(u8, u8),
    /// k\[i\].
    Gyroscopic(u8),
    /// g\[i\].
    GeneralizedForce(u8),
    /// Inertial position of point `p`, axis `k`.
    Position(u16, u8),
    /// Inertial velocity of point `p`, axis `k`.
    Velocity(u16, u8),
}

/// A straight-line program: instructions in evaluation order and the outputs it computes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Program {
    /// Instructions; each refers only to earlier ones.
    pub instructions: Vec<Instruction>,
    /// Each output and the instruction holding its value.
    pub outputs: Vec<(Output, u32)>,
}

/// Operation counts of a program.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    /// Additions and subtractions.
    pub additions: usize,
    /// Multiplications.
    pub multiplications: usize,
    /// Negations.
    pub negations: usize,
    /// sin and cos evaluations.
    pub trig: usize,
}

impl Counts {
    /// Arithmetic operations: additions, subtractions, multiplications and negations.
    pub fn operations(&self) -> usize {
        self.additions + self.multiplications + self.negations
    }
}

impl Program {
    /// Counts the operations.
    pub fn counts(&self) -> Counts {
        let mut c = Counts::default();
        for i in &self.instructions {
            match i {
                Instruction::Input(Symbol::Sin(_) | Symbol::Cos(_)) => c.trig += 1,
                Instruction::Add(..) | Instruction::Sub(..) => c.additions += 1,
                Instruction::Mul(..) => c.multiplications += 1,
                Instruction::Neg(_) => c.negations += 1,
                _ => {}
            }
        }
        c
    }

    /// Evaluates every instruction into `registers` (resized as needed), with `input`
    /// giving each input symbol's value. sin and cos are computed from the coordinates.
    pub fn run(&self, input: &impl Fn(Symbol) -> f64, registers: &mut Vec<f64>) {
        registers.clear();
        registers.reserve(self.instructions.len());
        for ins in &self.instructions {
            let r = &registers[..];
            let v = match *ins {
                Instruction::Input(Symbol::Sin(q)) => input(Symbol::Coordinate(q)).sin(),
                Instruction::Input(Symbol::Cos(q)) => input(Symbol::Coordinate(q)).cos(),
                Instruction::Input(s) => input(s),
                Instruction::Constant(bits) => f64::from_bits(bits),
                Instruction::Add(a, b) => r[a as usize] + r[b as usize],
                Instruction::Sub(a, b) => r[a as usize] - r[b as usize],
                Instruction::Mul(a, b) => r[a as usize] * r[b as usize],
                Instruction::Neg(a) => -r[a as usize],
            };
            registers.push(v);
        }
    }
}
