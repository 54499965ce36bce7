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
    /// ∂M\[i\]\[j\]/∂s (emitted for i <= j): see [`with_partials`](crate::with_partials).
    MassMatrixPartial(u8, u8, Symbol),
    /// ∂k\[i\]/∂s.
    GyroscopicPartial(u8, Symbol),
    /// ∂g\[i\]/∂s.
    GeneralizedForcePartial(u8, Symbol),
    /// ∂(inertial position of point `p`, axis `k`)/∂s.
    PositionPartial(u16, u8, Symbol),
    /// ∂(inertial velocity of point `p`, axis `k`)/∂s.
    VelocityPartial(u16, u8, Symbol),
}

impl Output {
    /// The output ∂self/∂s. Panics if `self` is already a partial.
    pub fn partial(self, s: Symbol) -> Output {
        match self {
            Output::MassMatrix(i, j) => Output::MassMatrixPartial(i, j, s),
            Output::Gyroscopic(i) => Output::GyroscopicPartial(i, s),
            Output::GeneralizedForce(i) => Output::GeneralizedForcePartial(i, s),
            Output::Position(p, k) => Output::PositionPartial(p, k, s),
            Output::Velocity(p, k) => Output::VelocityPartial(p, k, s),
            other => panic!("{other:?} is already a partial derivative"),
        }
    }

    /// For a partial ∂o/∂s, `Some((o, s))`; `None` for a value.
    pub fn as_partial(self) -> Option<(Output, Symbol)> {
        Some(match self {
            Output::MassMatrixPartial(i, j, s) => (Output::MassMatrix(i, j), s),
            Output::GyroscopicPartial(i, s) => (Output::Gyroscopic(i), s),
            Output::GeneralizedForcePartial(i, s) => (Output::GeneralizedForce(i), s),
            Output::PositionPartial(p, k, s) => (Output::Position(p, k), s),
            Output::VelocityPartial(p, k, s) => (Output::Velocity(p, k), s),
            _ => return None,
        })
    }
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

/// A kinematics program split by point, for computing only chosen points: what
/// `selected_point_kinematics` of the generated code is emitted from.
///
/// Points whose six outputs are the same instructions (coincident points: a motor at a
/// magnet's position) form one class and share one arm. An instruction belongs to the
/// `prefix` if the outputs of two or more classes use it (directly or through other
/// instructions), to the arm of a class if only that class's outputs use it, and to neither if
/// no output uses it. The sin/cos inputs are always in the prefix (the emitted code computes
/// them with one call). Every instruction keeps its place in program order, so the prefix and
/// each arm can be evaluated in order, the arm after the prefix.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct PointSplit {
    /// Instructions evaluated before any point's arm, in program order.
    pub prefix: Vec<u32>,
    /// Operation counts of the prefix.
    pub prefix_counts: Counts,
    /// One arm per class of coincident points, in the order of each class's first point.
    pub arms: Vec<PointArm>,
}

/// The instructions that only one class of coincident points needs.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct PointArm {
    /// The points of the class, ascending.
    pub points: Vec<u16>,
    /// Instructions only this class uses, in program order.
    pub instructions: Vec<u32>,
    /// Operation counts of `instructions`.
    pub counts: Counts,
    /// The instructions holding the class's position (axes 0, 1, 2) and velocity (axes 0, 1,
    /// 2), in that order.
    pub outputs: [u32; 6],
}

impl Counts {
    fn add(self, other: Counts) -> Counts {
        Counts {
            additions: self.additions + other.additions,
            multiplications: self.multiplications + other.multiplications,
            negations: self.negations + other.negations,
            trig: self.trig + other.trig,
        }
    }
}

impl Program {
    /// Counts the operations of the instructions at `indices`.
    pub fn counts_of(&self, indices: &[u32]) -> Counts {
        let instructions = indices.iter().map(|&i| self.instructions[i as usize]).collect();
        Program { instructions, outputs: Vec::new() }.counts()
    }

    /// Splits a kinematics program (outputs [`Output::Position`] and [`Output::Velocity`]
    /// of points `0..n_points`) by point; see [`PointSplit`].
    ///
    /// Panics if some point lacks one of its six outputs or another output is present.
    pub fn split_by_point(&self, n_points: usize) -> PointSplit {
        const MISSING: u32 = u32::MAX;
        let mut point_outputs = vec![[MISSING; 6]; n_points];
        for &(o, n) in &self.outputs {
            let (p, slot) = match o {
                Output::Position(p, k) => (p as usize, k as usize),
                Output::Velocity(p, k) => (p as usize, 3 + k as usize),
                other => panic!("output {other:?} in a kinematics program"),
            };
            assert!(p < n_points && slot < 6, "output {o:?} of a point out of range");
            point_outputs[p][slot] = n;
        }
        // Classes of coincident points, in the order of their first points.
        let mut arms: Vec<PointArm> = Vec::new();
        for (p, outputs) in point_outputs.iter().enumerate() {
            assert!(!outputs.contains(&MISSING), "point {p} lacks an output");
            match arms.iter_mut().find(|a| a.outputs == *outputs) {
                Some(arm) => arm.points.push(p as u16),
                None => arms.push(PointArm {
                    points: vec![p as u16],
                    outputs: *outputs,
                    ..PointArm::default()
                }),
            }
        }
        // The owner of each instruction: no class, one class, or shared.
        #[derive(Clone, Copy, PartialEq)]
        enum Owner {
            Unused,
            Class(usize),
            Shared,
        }
        let n = self.instructions.len();
        let mut owner = vec![Owner::Unused; n];
        let mut visited = vec![usize::MAX; n];
        let mut stack = Vec::new();
        for (c, arm) in arms.iter().enumerate() {
            stack.extend_from_slice(&arm.outputs);
            while let Some(i) = stack.pop() {
                let i = i as usize;
                if visited[i] == c {
                    continue;
                }
                visited[i] = c;
                owner[i] = match owner[i] {
                    Owner::Unused => Owner::Class(c),
                    _ => Owner::Shared,
                };
                match self.instructions[i] {
                    Instruction::Add(a, b) | Instruction::Sub(a, b) | Instruction::Mul(a, b) => {
                        stack.push(a);
                        stack.push(b);
                    }
                    Instruction::Neg(a) => stack.push(a),
                    Instruction::Input(_) | Instruction::Constant(_) => {}
                }
            }
        }
        let mut prefix = Vec::new();
        for (i, ins) in self.instructions.iter().enumerate() {
            let trig = matches!(ins, Instruction::Input(Symbol::Sin(_) | Symbol::Cos(_)));
            match owner[i] {
                Owner::Unused => {}
                Owner::Shared => prefix.push(i as u32),
                Owner::Class(_) if trig => prefix.push(i as u32),
                Owner::Class(c) => arms[c].instructions.push(i as u32),
            }
        }
        for arm in &mut arms {
            arm.counts = self.counts_of(&arm.instructions);
        }
        PointSplit { prefix_counts: self.counts_of(&prefix), prefix, arms }
    }
}

impl PointSplit {
    /// The arm that computes point `p`, if `p` is a point of the program.
    pub fn arm_of(&self, p: usize) -> Option<&PointArm> {
        self.arms.iter().find(|a| a.points.iter().any(|&q| q as usize == p))
    }

    /// Operations of computing the points `points` as `selected_point_kinematics` does: the
    /// prefix plus the arm of each class with a point in `points`, once however many of its
    /// points are chosen (repeats and coincident points are copies). Panics if a point is
    /// out of range.
    pub fn cost(&self, points: &[usize]) -> Counts {
        for &p in points {
            assert!(self.arm_of(p).is_some(), "point {p} out of range");
        }
        self.arms
            .iter()
            .filter(|a| a.points.iter().any(|&q| points.contains(&(q as usize))))
            .fold(self.prefix_counts, |c, a| c.add(a.counts))
    }
}
