//! Exact derivatives of a straight-line program, as a straight-line program: forward-mode
//! differentiation carried out on the instructions, once, when the program is built.
//!
//! Differentiating the program rather than the expressions keeps what CSE found: a tree's
//! expressions, expanded, would be exponential in its depth, but its program is not, and the
//! derivative of each instruction is one to three instructions on the values and tangents of
//! its operands (`d(ab) = da b + a db`). The value instructions are kept as they are; the
//! tangents are hash-consed with them and with each other, structural zeros and ones are
//! folded away (a coordinate that an instruction does not depend on costs nothing), signs are
//! carried rather than negated, and whatever no output needs is removed. The result computes
//! the values and their partial derivatives in one pass, sharing subexpressions between them,
//! which is what generated code and the tape engine evaluate.

use std::collections::HashMap;

use crate::expr::Symbol;
use crate::program::{Instruction, Program};

/// A tangent during the transformation: structurally zero, ±1, or ± an instruction.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Tangent {
    Zero,
    /// +1 (false) or -1 (true).
    Unit(bool),
    /// The instruction's value, negated if the flag is set.
    Node(u32, bool),
}

impl Tangent {
    fn negated(self) -> Tangent {
        match self {
            Tangent::Zero => Tangent::Zero,
            Tangent::Unit(n) => Tangent::Unit(!n),
            Tangent::Node(a, n) => Tangent::Node(a, !n),
        }
    }
}

/// The instructions being built, hash-consed.
struct Builder {
    instructions: Vec<Instruction>,
    index: HashMap<Instruction, u32>,
}

impl Builder {
    fn push(&mut self, ins: Instruction) -> u32 {
        let ins = match ins {
            Instruction::Add(a, b) if a > b => Instruction::Add(b, a),
            Instruction::Mul(a, b) if a > b => Instruction::Mul(b, a),
            other => other,
        };
        if let Some(&n) = self.index.get(&ins) {
            return n;
        }
        let n = self.instructions.len() as u32;
        self.instructions.push(ins);
        self.index.insert(ins, n);
        n
    }

    /// The instruction holding `t`'s magnitude (materialising 1 where needed) and its sign.
    fn node(&mut self, t: Tangent) -> Option<(u32, bool)> {
        match t {
            Tangent::Zero => None,
            Tangent::Unit(n) => Some((self.push(Instruction::Constant(1f64.to_bits())), n)),
            Tangent::Node(a, n) => Some((a, n)),
        }
    }

    fn add(&mut self, x: Tangent, y: Tangent) -> Tangent {
        let (Some((a, na)), Some((b, nb))) = (self.node(x), self.node(y)) else {
            return if x == Tangent::Zero { y } else { x };
        };
        match (na, nb) {
            (false, false) => Tangent::Node(self.push(Instruction::Add(a, b)), false),
            (true, true) => Tangent::Node(self.push(Instruction::Add(a, b)), true),
            (false, true) => Tangent::Node(self.push(Instruction::Sub(a, b)), false),
            (true, false) => Tangent::Node(self.push(Instruction::Sub(b, a)), false),
        }
    }

    /// `t` times the value of instruction `v`.
    fn scale(&mut self, t: Tangent, v: u32) -> Tangent {
        match t {
            Tangent::Zero => Tangent::Zero,
            Tangent::Unit(n) => Tangent::Node(v, n),
            Tangent::Node(a, n) => Tangent::Node(self.push(Instruction::Mul(a, v)), n),
        }
    }

    /// An instruction holding `t` with its sign, for an output.
    fn signed(&mut self, t: Tangent) -> Option<u32> {
        let (a, negative) = self.node(t)?;
        Some(if negative { self.push(Instruction::Neg(a)) } else { a })
    }
}

/// `program` with the partial derivatives of its outputs added: for every output `o` and every
/// symbol `s` of `wrt`, the output `o.partial(s)` (∂o/∂s) where it is not identically zero; a
/// derivative that is absent is zero at every state. The outputs of `program` come first, in
/// their order, then the partials by symbol in the order of `wrt`, each in the order of the
/// outputs.
///
/// A symbol of `wrt` may be any input of a program but sin, cos and named intermediates
/// (a coordinate's sin and cos are differentiated through it: d sin q = cos q dq). Panics on
/// such a symbol, or on an output that is itself a partial.
pub fn with_partials(program: &Program, wrt: &[Symbol]) -> Program {
    for &s in wrt {
        assert!(
            !matches!(s, Symbol::Sin(_) | Symbol::Cos(_) | Symbol::Aux(_)),
            "cannot differentiate with respect to {s}"
        );
    }
    let mut b = Builder { instructions: program.instructions.clone(), index: HashMap::new() };
    for (i, &ins) in program.instructions.iter().enumerate() {
        b.index.entry(ins).or_insert(i as u32);
    }
    let mut outputs = program.outputs.clone();
    let n = program.instructions.len();
    let mut tangents = vec![Tangent::Zero; n];
    for &s in wrt {
        for i in 0..n {
            tangents[i] = match program.instructions[i] {
                Instruction::Input(Symbol::Sin(q)) if s == Symbol::Coordinate(q) => {
                    Tangent::Node(b.push(Instruction::Input(Symbol::Cos(q))), false)
                }
                Instruction::Input(Symbol::Cos(q)) if s == Symbol::Coordinate(q) => {
                    Tangent::Node(b.push(Instruction::Input(Symbol::Sin(q))), true)
                }
                Instruction::Input(x) if x == s => Tangent::Unit(false),
                Instruction::Input(_) | Instruction::Constant(_) => Tangent::Zero,
                Instruction::Add(x, y) => b.add(tangents[x as usize], tangents[y as usize]),
                Instruction::Sub(x, y) => {
                    b.add(tangents[x as usize], tangents[y as usize].negated())
                }
                Instruction::Neg(x) => tangents[x as usize].negated(),
                Instruction::Mul(x, y) => {
                    let dx = b.scale(tangents[x as usize], y);
                    let dy = b.scale(tangents[y as usize], x);
                    b.add(dx, dy)
                }
            };
        }
        for &(o, node) in &program.outputs {
            if let Some(d) = b.signed(tangents[node as usize]) {
                outputs.push((o.partial(s), d));
            }
        }
    }
    crate::cse::finished(Program { instructions: b.instructions, outputs })
}
