//! Common-subexpression elimination: from canonical expressions to a straight-line program.
//!
//! Each polynomial is turned into a small computation by multivariate Horner factoring: take
//! out a symbol, recurse on quotient and remainder; group equal coefficients of otherwise
//! unrelated terms. The symbol is one of the four that occur in the most terms, the one for
//! which greedy factoring of the quotient and remainder (always the most frequent symbol)
//! needs the fewest new operations. Every sub-polynomial and every instruction is
//! hash-consed, so a subexpression that occurs anywhere in the outputs (or in their named
//! intermediates) is computed once. Sign is carried alongside a value so that `a + (-b)`
//! becomes one subtraction and `p` and `-p` share their code.
//!
//! Before that, the named linear forms (the resultant force and moment of the point forces)
//! share their partial sums (`share_partial_sums`), which hash-consing alone would not
//! find because each form is summed in its own order.

use crate::coef::Coef;
use crate::expr::{Context, Expr, Monomial, Symbol};
use crate::program::{Instruction, Output, Program};

// rustc's hash: the keys here are small, trusted and hashed very often, so SipHash's
// protection is not needed and its cost is.
pub(crate) use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};

#[derive(Clone, Copy, Debug)]
struct Signed {
    node: u32,
    negative: bool,
}

/// Builds one program from many outputs, sharing all common subexpressions.
pub struct Builder<'a> {
    context: &'a Context,
    /// Definitions that replace or extend the context's (see [`share_partial_sums`]).
    rewritten: HashMap<u32, Expr>,
    program: Program,
    index: HashMap<Instruction, u32>,
    memo: HashMap<Expr, Signed>,
    aux: HashMap<u32, Signed>,
}

impl<'a> Builder<'a> {
    /// A builder for expressions that may use the named quantities of `context`.
    pub fn new(context: &'a Context) -> Builder<'a> {
        Builder {
            context,
            rewritten: share_partial_sums(context),
            program: Program::default(),
            index: HashMap::default(),
            memo: HashMap::default(),
            aux: HashMap::default(),
        }
    }

    /// Adds an output.
    pub fn output(&mut self, output: Output, value: &Expr) {
        let s = self.expr(value);
        let node = if s.negative { self.push(Instruction::Neg(s.node)) } else { s.node };
        self.program.outputs.push((output, node));
    }

    /// The finished program, without instructions that no output needs.
    pub fn finish(self) -> Program {
        finished(self.program)
    }

    /// The program of the outputs added so far, as [`Builder::finish`] would give it; more
    /// outputs can still be added. (A builder is deterministic, so this is the program that
    /// a builder given only these outputs would produce.)
    pub fn snapshot(&self) -> Program {
        finished(self.program.clone())
    }

    fn push(&mut self, ins: Instruction) -> u32 {
        intern(&mut self.program.instructions, &mut self.index, ins)
    }

    fn constant(&mut self, c: &Coef) -> Signed {
        let v = c.abs().to_f64();
        Signed { node: self.push(Instruction::Constant(v.to_bits())), negative: c.is_negative() }
    }

    fn symbol(&mut self, s: Symbol) -> Signed {
        match s {
            Symbol::Aux(n) => {
                if let Some(&v) = self.aux.get(&n) {
                    return v;
                }
                let def = match self.rewritten.get(&n) {
                    Some(d) => d.clone(),
                    None => self.context.definition(n).clone(),
                };
                let v = self.expr(&def);
                self.aux.insert(n, v);
                v
            }
            other => Signed { node: self.push(Instruction::Input(other)), negative: false },
        }
    }

    fn mul(&mut self, a: Signed, b: Signed) -> Signed {
        Signed {
            node: self.push(Instruction::Mul(a.node, b.node)),
            negative: a.negative != b.negative,
        }
    }

    fn add(&mut self, a: Signed, b: Signed) -> Signed {
        match (a.negative, b.negative) {
            (false, false) => {
                Signed { node: self.push(Instruction::Add(a.node, b.node)), negative: false }
            }
            (false, true) => {
                Signed { node: self.push(Instruction::Sub(a.node, b.node)), negative: false }
            }
            (true, false) => {
                Signed { node: self.push(Instruction::Sub(b.node, a.node)), negative: false }
            }
            (true, true) => {
                Signed { node: self.push(Instruction::Add(a.node, b.node)), negative: true }
            }
        }
    }

    fn power(&mut self, s: Symbol, e: u32) -> Signed {
        let base = self.symbol(s);
        let mut acc = base;
        for _ in 1..e {
            acc = self.mul(acc, base);
        }
        acc
    }

    /// A product of factors. Pairs whose product the program already computes are taken
    /// first, so that `a*b*c` reuses an existing `a*c`.
    fn monomial(&mut self, m: &Monomial) -> Option<Signed> {
        let mut factors: Vec<Signed> = m.0.iter().map(|&(s, e)| self.power(s, e)).collect();
        while factors.len() > 1 {
            let mut pair = (0, 1);
            'search: for i in 0..factors.len() {
                for j in i + 1..factors.len() {
                    let (a, b) = (
                        factors[i].node.min(factors[j].node),
                        factors[i].node.max(factors[j].node),
                    );
                    if self.index.contains_key(&Instruction::Mul(a, b)) {
                        pair = (i, j);
                        break 'search;
                    }
                }
            }
            let b = factors.remove(pair.1);
            let a = factors.remove(pair.0);
            let p = self.mul(a, b);
            factors.insert(pair.0, p);
        }
        factors.pop()
    }

    fn term(&mut self, m: &Monomial, c: &Coef) -> Signed {
        let Some(product) = self.monomial(m) else {
            return self.constant(c);
        };
        if c.abs().is_one() {
            Signed { node: product.node, negative: product.negative != c.is_negative() }
        } else {
            let k = self.constant(c);
            self.mul(k, product)
        }
    }

    fn expr(&mut self, e: &Expr) -> Signed {
        let terms = e.terms();
        if terms.is_empty() {
            return self.constant(&Coef::zero());
        }
        if terms[0].1.is_negative() {
            let s = self.expr(&e.neg());
            return Signed { node: s.node, negative: !s.negative };
        }
        if let Some(&s) = self.memo.get(e) {
            return s;
        }
        let result = if terms.len() == 1 {
            self.term(&terms[0].0, &terms[0].1)
        } else if let Some(x) = self.best_split(e) {
            let (quotient, rest) = split(e, x);
            let q = self.expr(&quotient);
            let xs = self.symbol(x);
            let product = self.mul(xs, q);
            if rest.is_empty() {
                product
            } else {
                let r = self.expr(&rest);
                self.add(product, r)
            }
        } else {
            self.sum_by_coefficient(e)
        };
        self.memo.insert(e.clone(), result);
        result
    }

    /// The symbol to factor out of `e`: of the most frequent ones (see
    /// [`candidate_symbols`]), the one whose factoring is estimated cheapest.
    fn best_split(&self, e: &Expr) -> Option<Symbol> {
        let candidates = candidate_symbols(e, SEARCH_WIDTH);
        if candidates.len() <= 1 {
            return candidates.first().copied();
        }
        let mut estimates = HashMap::default();
        let mut best: Option<(usize, Symbol)> = None;
        for x in candidates {
            let (q, r) = split(e, x);
            let cost = 1
                + self.estimate(&q, &mut estimates, SEARCH_DEPTH)
                + if r.is_empty() {
                    0
                } else {
                    1 + self.estimate(&r, &mut estimates, SEARCH_DEPTH)
                };
            if best.is_none_or(|(c, _)| cost < c) {
                best = Some((cost, x));
            }
        }
        best.map(|(_, x)| x)
    }

    /// Estimated number of new operations to compute `e` (what the program already has is
    /// free; shared subexpressions within `e` are not noticed).
    fn estimate(&self, e: &Expr, estimates: &mut HashMap<Expr, usize>, depth: u32) -> usize {
        let terms = e.terms();
        if terms.is_empty() {
            return 0;
        }
        if terms[0].1.is_negative() {
            return self.estimate(&e.neg(), estimates, depth);
        }
        if self.memo.contains_key(e) {
            return 0;
        }
        if let Some(&c) = estimates.get(e) {
            return c;
        }
        let cost = if terms.len() == 1 {
            let (m, c) = &terms[0];
            (m.degree() as usize).saturating_sub(1)
                + usize::from(!c.abs().is_one() && m.degree() > 0)
        } else {
            let width = if depth > 0 { SEARCH_WIDTH } else { 1 };
            let candidates = candidate_symbols(e, width);
            if candidates.is_empty() {
                // A sum of unrelated terms.
                terms.len() - 1
                    + terms
                        .iter()
                        .map(|(m, c)| {
                            (m.degree() as usize).saturating_sub(1)
                                + usize::from(!c.abs().is_one() && m.degree() > 0)
                        })
                        .sum::<usize>()
            } else {
                candidates
                    .into_iter()
                    .map(|x| {
                        let (q, r) = split(e, x);
                        1 + self.estimate(&q, estimates, depth.saturating_sub(1))
                            + if r.is_empty() {
                                0
                            } else {
                                1 + self.estimate(&r, estimates, depth.saturating_sub(1))
                            }
                    })
                    .min()
                    .expect("candidates are not empty")
            }
        };
        estimates.insert(e.clone(), cost);
        cost
    }

    /// A sum of terms with no symbol in common: terms whose coefficients agree in magnitude
    /// are summed first and multiplied once.
    fn sum_by_coefficient(&mut self, e: &Expr) -> Signed {
        // Groups in the order their magnitudes first appear (the program does not depend on
        // hashing); found through a map, since a sum over thousands of force points has as
        // many distinct coefficients, and a linear search made its CSE quadratic.
        let mut groups: Vec<(Coef, Vec<(Monomial, Coef)>)> = Vec::new();
        let mut group_of: HashMap<Coef, usize> = HashMap::default();
        for (m, c) in e.terms() {
            let mag = c.abs();
            let sign = if c.is_negative() { Coef::int(-1) } else { Coef::one() };
            match group_of.get(&mag) {
                Some(&g) => groups[g].1.push((m.clone(), sign)),
                None => {
                    group_of.insert(mag.clone(), groups.len());
                    groups.push((mag, vec![(m.clone(), sign)]));
                }
            }
        }
        let mut acc: Option<Signed> = None;
        for (mag, members) in groups {
            let part = if members.len() > 1 && !mag.is_one() {
                let inner = self.expr(&Expr::from_terms(members));
                let k = self.constant(&mag);
                self.mul(k, inner)
            } else {
                let mut sum: Option<Signed> = None;
                for (m, sign) in members {
                    let t = self.term(&m, &(&sign * &mag));
                    sum = Some(match sum {
                        None => t,
                        Some(s) => self.add(s, t),
                    });
                }
                sum.expect("group is not empty")
            };
            acc = Some(match acc {
                None => part,
                Some(a) => self.add(a, part),
            });
        }
        acc.expect("expression is not empty")
    }
}

/// The index of `ins` in `instructions`, appended if it is not there yet (`index` maps every
/// instruction to its place): hash-consing, with the operands of the commutative operations in
/// ascending order so that `a + b` and `b + a` are one instruction.
pub(crate) fn intern(
    instructions: &mut Vec<Instruction>,
    index: &mut HashMap<Instruction, u32>,
    ins: Instruction,
) -> u32 {
    let ins = match ins {
        Instruction::Add(a, b) if a > b => Instruction::Add(b, a),
        Instruction::Mul(a, b) if a > b => Instruction::Mul(b, a),
        other => other,
    };
    *index.entry(ins).or_insert_with(|| {
        instructions.push(ins);
        instructions.len() as u32 - 1
    })
}

/// A builder's program without the instructions that no output needs, with output
/// negations folded where possible.
pub(crate) fn finished(program: Program) -> Program {
    let Program { mut instructions, mut outputs } = program;
    fold_output_negations(&mut instructions, &mut outputs);
    let mut live = vec![false; instructions.len()];
    for &(_, n) in &outputs {
        live[n as usize] = true;
    }
    for i in (0..instructions.len()).rev() {
        if live[i] {
            for operand in operands(&instructions[i]) {
                live[operand as usize] = true;
            }
        }
    }
    let mut renumber = vec![u32::MAX; instructions.len()];
    let mut kept = Vec::with_capacity(instructions.len());
    for (i, ins) in instructions.into_iter().enumerate() {
        if live[i] {
            renumber[i] = kept.len() as u32;
            let r = |n: u32| renumber[n as usize];
            kept.push(match ins {
                Instruction::Add(a, b) => Instruction::Add(r(a), r(b)),
                Instruction::Sub(a, b) => Instruction::Sub(r(a), r(b)),
                Instruction::Mul(a, b) => Instruction::Mul(r(a), r(b)),
                Instruction::Neg(a) => Instruction::Neg(r(a)),
                other => other,
            });
        }
    }
    let outputs = outputs.into_iter().map(|(o, n)| (o, renumber[n as usize])).collect();
    Program { instructions: kept, outputs }
}

/// The most term pairs [`share_partial_sums`] searches (the conveyor has 1 470, the test
/// vehicle fewer).
const MAX_PARTIAL_SUM_PAIRS: usize = 20_000;

/// A term of a linear form in [`share_partial_sums`].
#[derive(Clone)]
struct LinearTerm {
    /// The variable's rank (see there).
    var: u32,
    /// Which magnitude the coefficient has.
    class: u32,
    negative: bool,
    coef: Coef,
}

/// Shares partial sums between the named linear forms of a context (the resultant force and
/// moment of the point forces, whose terms are the force components with geometry
/// coefficients): repeatedly names the sum or difference of two symbols that occurs, up to a
/// common factor, in the most forms (at least two), and rewrites those forms with it. Points
/// at the same place, or symmetric ones, make many such pairs. Returns the new definitions
/// (named `Aux` ids from the context's count on) and the rewritten ones.
fn share_partial_sums(context: &Context) -> HashMap<u32, Expr> {
    let is_linear =
        |e: &Expr| e.len() >= 2 && e.terms().iter().all(|(m, _)| m.0.len() == 1 && m.0[0].1 == 1);
    let forms: Vec<(u32, Vec<(Symbol, Coef)>)> = context
        .definitions()
        .iter()
        .enumerate()
        .filter(|(_, (_, e))| is_linear(e))
        .map(|(id, (_, e))| {
            (id as u32, e.terms().iter().map(|(m, c)| (m.0[0].0, c.clone())).collect())
        })
        .collect();
    let mut rewritten = HashMap::default();
    // Each round looks at every pair of terms of a form, so the search grows with the cube of
    // the number of points; past a few hundred pairs in all the sharing (worth a few operations
    // for vehicles with symmetric heads) is not worth it, and a geometry of thousands of points
    // must not take minutes.
    let pairs: usize = forms.iter().map(|(_, f)| f.len() * f.len().saturating_sub(1) / 2).sum();
    if forms.len() < 2 || pairs > MAX_PARTIAL_SUM_PAIRS {
        return rewritten;
    }
    // Each term as (variable, magnitude class, negative). A variable's number is its rank in
    // the order of ties: partial sums first (oldest first), so that sums become balanced
    // trees rather than chains, then the original symbols in symbol order.
    const ORIGINAL: u32 = 1 << 20;
    let mut symbols: Vec<Symbol> =
        forms.iter().flat_map(|(_, f)| f.iter().map(|(s, _)| *s)).collect();
    symbols.sort();
    symbols.dedup();
    let mut sums: Vec<Symbol> = Vec::new();
    let mut magnitudes: Vec<Coef> = Vec::new();
    let mut class = |c: &Coef| -> u32 {
        let m = c.abs();
        match magnitudes.iter().position(|x| *x == m) {
            Some(k) => k as u32,
            None => {
                magnitudes.push(m);
                (magnitudes.len() - 1) as u32
            }
        }
    };
    let mut forms: Vec<(u32, Vec<LinearTerm>)> = forms
        .into_iter()
        .map(|(id, f)| {
            let terms = f
                .into_iter()
                .map(|(s, c)| {
                    let v = ORIGINAL + symbols.binary_search(&s).expect("known") as u32;
                    LinearTerm { var: v, class: class(&c), negative: c.is_negative(), coef: c }
                })
                .collect();
            (id, terms)
        })
        .collect();
    let symbol = |v: u32, sums: &[Symbol]| {
        if v >= ORIGINAL {
            symbols[(v - ORIGINAL) as usize]
        } else {
            sums[v as usize]
        }
    };
    let mut next_id = context.definitions().len() as u32;
    let mut keys: Vec<u64> = Vec::new();
    loop {
        // One key (a, b, opposite signs), a < b, for each form with c x_a +- c x_b.
        keys.clear();
        for (_, f) in &forms {
            for (i, x) in f.iter().enumerate() {
                for y in &f[i + 1..] {
                    if x.class == y.class {
                        let (a, b) = (x.var.min(y.var) as u64, x.var.max(y.var) as u64);
                        keys.push((a << 33) | (b << 1) | u64::from(x.negative != y.negative));
                    }
                }
            }
        }
        keys.sort_unstable();
        // The most frequent pair (at least twice); of equally frequent ones the first key.
        let mut best: Option<(usize, u64)> = None;
        for run in keys.chunk_by(|x, y| x == y) {
            if run.len() >= 2 && best.is_none_or(|(n, _)| run.len() > n) {
                best = Some((run.len(), run[0]));
            }
        }
        let Some((_, key)) = best else { break };
        let (a, b, opposite) =
            ((key >> 33) as u32, ((key >> 1) & 0xffff_ffff) as u32, key & 1 == 1);
        let sign = Coef::int(if opposite { -1 } else { 1 });
        let id = next_id;
        next_id += 1;
        let sum = Expr::symbol(symbol(a, &sums)).add(&Expr::symbol(symbol(b, &sums)).scale(&sign));
        rewritten.insert(id, sum);
        let named = sums.len() as u32;
        sums.push(Symbol::Aux(id));
        for (_, f) in &mut forms {
            let i = f.iter().position(|t| t.var == a);
            let j = f.iter().position(|t| t.var == b);
            if let (Some(i), Some(j)) = (i, j) {
                if f[i].class == f[j].class && (f[i].negative != f[j].negative) == opposite {
                    let t = LinearTerm { var: named, ..f[i].clone() };
                    f.retain(|t| t.var != a && t.var != b);
                    f.push(t);
                }
            }
        }
    }
    if next_id > context.definitions().len() as u32 {
        for (id, f) in forms {
            let terms = f
                .into_iter()
                .map(|t| (Monomial(vec![(symbol(t.var, &sums), 1)]), t.coef))
                .collect();
            rewritten.insert(id, Expr::from_terms(terms));
        }
    }
    rewritten
}

/// How many candidate symbols the factoring compares at each step.
const SEARCH_WIDTH: usize = 4;
/// How many levels below a decision the estimate still compares candidates.
const SEARCH_DEPTH: u32 = 0;

/// Up to `width` symbols occurring in the most terms (at least two), most frequent first;
/// ties go to the first in symbol order, which keeps the output deterministic.
fn candidate_symbols(e: &Expr, width: usize) -> Vec<Symbol> {
    let mut counts: HashMap<Symbol, usize> = HashMap::default();
    for (m, _) in e.terms() {
        for &(s, _) in &m.0 {
            *counts.entry(s).or_insert(0) += 1;
        }
    }
    let mut counts: Vec<(Symbol, usize)> = counts.into_iter().filter(|&(_, n)| n >= 2).collect();
    counts.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    counts.into_iter().take(width).map(|(s, _)| s).collect()
}

/// e = x * quotient + rest, with no `x` in `rest`.
fn split(e: &Expr, x: Symbol) -> (Expr, Expr) {
    let (mut quotient, mut rest) = (Vec::new(), Vec::new());
    for (m, c) in e.terms() {
        match m.divide(x) {
            Some(q) => quotient.push((q, c.clone())),
            None => rest.push((m.clone(), c.clone())),
        }
    }
    (Expr::from_terms(quotient), Expr::from_terms(rest))
}

pub(crate) fn operands(ins: &Instruction) -> Vec<u32> {
    match *ins {
        Instruction::Add(a, b) | Instruction::Sub(a, b) | Instruction::Mul(a, b) => vec![a, b],
        Instruction::Neg(a) => vec![a],
        _ => Vec::new(),
    }
}

/// Removes a negation at an output where the negated value is used nowhere else and its sign
/// can be absorbed: `-(a - b)` is `b - a`, `-(c x)` is `(-c) x`, `-(a + b)` is `(-a) - b`
/// when `a` can itself absorb a sign.
fn fold_output_negations(instructions: &mut [Instruction], outputs: &mut [(Output, u32)]) {
    let mut uses = vec![0u32; instructions.len()];
    for ins in instructions.iter() {
        for o in operands(ins) {
            uses[o as usize] += 1;
        }
    }
    for &(_, n) in outputs.iter() {
        uses[n as usize] += 1;
    }
    for out in outputs.iter_mut() {
        if let Instruction::Neg(x) = instructions[out.1 as usize] {
            if uses[out.1 as usize] == 1
                && uses[x as usize] == 1
                && absorb_sign(instructions, &uses, x)
            {
                out.1 = x;
            }
        }
    }
}

/// Rewrites instruction `x` (used once) in place so that it computes its own negation;
/// false if that is not possible without a new instruction.
fn absorb_sign(instructions: &mut [Instruction], uses: &[u32], x: u32) -> bool {
    let single = |n: u32| uses[n as usize] == 1;
    match instructions[x as usize] {
        Instruction::Sub(a, b) => {
            instructions[x as usize] = Instruction::Sub(b, a);
            true
        }
        Instruction::Constant(bits) => {
            instructions[x as usize] = Instruction::Constant((-f64::from_bits(bits)).to_bits());
            true
        }
        Instruction::Mul(a, b) => {
            (single(a) && absorb_sign(instructions, uses, a))
                || (single(b) && absorb_sign(instructions, uses, b))
        }
        Instruction::Add(a, b) => {
            if single(a) && absorb_sign(instructions, uses, a) {
                instructions[x as usize] = Instruction::Sub(a, b);
                true
            } else if single(b) && absorb_sign(instructions, uses, b) {
                instructions[x as usize] = Instruction::Sub(b, a);
                true
            } else {
                false
            }
        }
        _ => false,
    }
}
