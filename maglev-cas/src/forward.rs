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

use crate::cse::HashMap;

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
        crate::cse::intern(&mut self.instructions, &mut self.index, ins)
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
    let mut b = Builder { instructions: program.instructions.clone(), index: HashMap::default() };
    for (i, &ins) in program.instructions.iter().enumerate() {
        b.index.entry(ins).or_insert(i as u32);
    }
    let mut outputs = program.outputs.clone();
    let n = program.instructions.len();
    // Who uses each instruction, and which outputs each instruction holds: a direction's
    // tangents are propagated only through the instructions that depend on its symbol (a point
    // force reaches a few sums of g, a coordinate much of the program), so that differentiating
    // by many symbols costs what their dependencies cost, not their number times the program.
    let mut users: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (i, ins) in program.instructions.iter().enumerate() {
        for operand in crate::cse::operands(ins) {
            users[operand as usize].push(i as u32);
        }
    }
    let mut holds: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (k, &(_, node)) in program.outputs.iter().enumerate() {
        holds[node as usize].push(k);
    }
    // The instructions that load each symbol (a coordinate's sin and cos under the coordinate).
    let mut loads: HashMap<Symbol, Vec<u32>> = HashMap::default();
    for (i, ins) in program.instructions.iter().enumerate() {
        if let Instruction::Input(x) = *ins {
            let by = match x {
                Symbol::Sin(q) | Symbol::Cos(q) => Symbol::Coordinate(q),
                other => other,
            };
            loads.entry(by).or_default().push(i as u32);
        }
    }
    let mut tangents = vec![Tangent::Zero; n];
    let mut reached = vec![false; n];
    let mut order: Vec<u32> = Vec::new();
    for &s in wrt {
        // The instructions that depend on s, in program order.
        order.clear();
        let mut stack: Vec<u32> = loads.get(&s).cloned().unwrap_or_default();
        while let Some(i) = stack.pop() {
            if !std::mem::replace(&mut reached[i as usize], true) {
                order.push(i);
                stack.extend_from_slice(&users[i as usize]);
            }
        }
        order.sort_unstable();
        for &i in &order {
            let i = i as usize;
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
        let mut held: Vec<usize> =
            order.iter().flat_map(|&i| holds[i as usize].iter().copied()).collect();
        held.sort_unstable();
        for k in held {
            let (o, node) = program.outputs[k];
            if let Some(d) = b.signed(tangents[node as usize]) {
                outputs.push((o.partial(s), d));
            }
        }
        for &i in &order {
            tangents[i as usize] = Tangent::Zero;
            reached[i as usize] = false;
        }
    }
    crate::cse::finished(Program { instructions: b.instructions, outputs })
}
