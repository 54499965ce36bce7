//! Property tests of the CAS against an independent reference: random expression *trees*
//! (this file's own small enum) evaluated directly with `f64` and with dual numbers, never
//! through the CAS.
//!
//! - normal form: `Expr` built by the CAS operations has the tree's value, satisfies the
//!   invariants of the canonical form, and equal functions are equal data;
//! - substitution and `Context::expand`/`Context::eval` preserve value;
//! - CSE: a `cse::Builder` program run with `Program::run` has the expressions' values;
//! - `diff::partial` and `diff::time_derivative` agree with dual numbers and with central
//!   finite differences of the tree, including the chain rule through `Context` names.

use maglev_cas::Builder;
use maglev_cas::Coef;
use maglev_cas::{partial, time_derivative, Partial};
use maglev_cas::{Context, Expr, Symbol};
use maglev_cas::{Instruction, Output};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;

// ---------------------------------------------------------------------------------------------
// The reference: expression trees and their direct evaluation.

#[derive(Clone, Debug)]
enum Tree {
    Int(i64),
    /// A float constant (converted exactly by `Coef::from_f64`).
    Float(f64),
    /// A plain symbol: never `Sin`, `Cos` or `Aux`.
    Sym(Symbol),
    /// sin of coordinate i.
    Sin(u8),
    /// cos of coordinate i.
    Cos(u8),
    /// The k-th named quantity of the context.
    Aux(usize),
    Add(Box<Tree>, Box<Tree>),
    Sub(Box<Tree>, Box<Tree>),
    Mul(Box<Tree>, Box<Tree>),
    Neg(Box<Tree>),
    Pow(Box<Tree>, u32),
    Scale(f64, Box<Tree>),
}

use Tree::*;

fn add(a: Tree, b: Tree) -> Tree {
    Add(Box::new(a), Box::new(b))
}
fn sub(a: Tree, b: Tree) -> Tree {
    Sub(Box::new(a), Box::new(b))
}
fn mul(a: Tree, b: Tree) -> Tree {
    Mul(Box::new(a), Box::new(b))
}
fn pow(a: Tree, n: u32) -> Tree {
    Pow(Box::new(a), n)
}

/// Numbers the tree can be evaluated in.
trait Num: Copy {
    fn constant(x: f64) -> Self;
    fn add(self, o: Self) -> Self;
    fn sub(self, o: Self) -> Self;
    fn mul(self, o: Self) -> Self;
    fn neg(self) -> Self;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
}

impl Num for f64 {
    fn constant(x: f64) -> Self {
        x
    }
    fn add(self, o: Self) -> Self {
        self + o
    }
    fn sub(self, o: Self) -> Self {
        self - o
    }
    fn mul(self, o: Self) -> Self {
        self * o
    }
    fn neg(self) -> Self {
        -self
    }
    fn sin(self) -> Self {
        f64::sin(self)
    }
    fn cos(self) -> Self {
        f64::cos(self)
    }
}

/// A dual number v + d eps, eps^2 = 0: exact first derivatives of the tree.
#[derive(Clone, Copy, Debug)]
struct Dual {
    v: f64,
    d: f64,
}

impl Num for Dual {
    fn constant(x: f64) -> Self {
        Dual { v: x, d: 0.0 }
    }
    fn add(self, o: Self) -> Self {
        Dual { v: self.v + o.v, d: self.d + o.d }
    }
    fn sub(self, o: Self) -> Self {
        Dual { v: self.v - o.v, d: self.d - o.d }
    }
    fn mul(self, o: Self) -> Self {
        Dual { v: self.v * o.v, d: self.d * o.v + self.v * o.d }
    }
    fn neg(self) -> Self {
        Dual { v: -self.v, d: -self.d }
    }
    fn sin(self) -> Self {
        Dual { v: self.v.sin(), d: self.d * self.v.cos() }
    }
    fn cos(self) -> Self {
        Dual { v: self.v.cos(), d: -self.d * self.v.sin() }
    }
}

/// Magnitude bounds of a dual evaluation (every operation on absolute values, sin and cos
/// bounded by 1): the scale against which rounding errors are measured.
#[derive(Clone, Copy, Debug)]
struct Bound {
    v: f64,
    d: f64,
}

impl Num for Bound {
    fn constant(x: f64) -> Self {
        Bound { v: x.abs(), d: 0.0 }
    }
    fn add(self, o: Self) -> Self {
        Bound { v: self.v + o.v, d: self.d + o.d }
    }
    fn sub(self, o: Self) -> Self {
        self.add(o)
    }
    fn mul(self, o: Self) -> Self {
        Bound { v: self.v * o.v, d: self.d * o.v + self.v * o.d }
    }
    fn neg(self) -> Self {
        self
    }
    fn sin(self) -> Self {
        Bound { v: 1.0, d: self.d }
    }
    fn cos(self) -> Self {
        Bound { v: 1.0, d: self.d }
    }
}

/// Evaluates a tree: `leaf` gives each plain symbol (sin and cos are taken of the coordinate's
/// value), `aux[k]` the value of the k-th named quantity.
fn eval<N: Num>(t: &Tree, leaf: &impl Fn(Symbol) -> N, aux: &[N]) -> N {
    match t {
        Int(n) => N::constant(*n as f64),
        Float(x) => N::constant(*x),
        Sym(s) => leaf(*s),
        Sin(q) => leaf(Symbol::Coordinate(*q)).sin(),
        Cos(q) => leaf(Symbol::Coordinate(*q)).cos(),
        Aux(k) => aux[*k],
        Add(a, b) => eval(a, leaf, aux).add(eval(b, leaf, aux)),
        Sub(a, b) => eval(a, leaf, aux).sub(eval(b, leaf, aux)),
        Mul(a, b) => eval(a, leaf, aux).mul(eval(b, leaf, aux)),
        Neg(a) => eval(a, leaf, aux).neg(),
        Pow(a, n) => {
            let x = eval(a, leaf, aux);
            (0..*n).fold(N::constant(1.0), |acc, _| acc.mul(x))
        }
        Scale(k, a) => N::constant(*k).mul(eval(a, leaf, aux)),
    }
}

/// Evaluates named quantities in order (each may use the earlier ones), then a tree.
fn eval_with_defs<N: Num>(t: &Tree, defs: &[Tree], leaf: &impl Fn(Symbol) -> N) -> N {
    let mut aux = Vec::with_capacity(defs.len());
    for d in defs {
        let v = eval(d, leaf, &aux);
        aux.push(v);
    }
    eval(t, leaf, &aux)
}

/// The tree with every leaf `Sym(s)` replaced by `r` (`Sin`/`Cos` leaves are left alone).
fn replace(t: &Tree, s: Symbol, r: &Tree) -> Tree {
    let go = |a: &Tree| Box::new(replace(a, s, r));
    match t {
        Sym(x) if *x == s => r.clone(),
        Add(a, b) => Add(go(a), go(b)),
        Sub(a, b) => Sub(go(a), go(b)),
        Mul(a, b) => Mul(go(a), go(b)),
        Neg(a) => Neg(go(a)),
        Pow(a, n) => Pow(go(a), *n),
        Scale(k, a) => Scale(*k, go(a)),
        leaf => leaf.clone(),
    }
}

/// The tree built with the CAS's operations.
fn build(t: &Tree, aux: &[Expr]) -> Expr {
    match t {
        Int(n) => Expr::int(*n),
        Float(x) => Expr::constant(Coef::from_f64(*x).unwrap()),
        Sym(s) => Expr::symbol(*s),
        Sin(q) => Expr::symbol(Symbol::Sin(*q)),
        Cos(q) => Expr::symbol(Symbol::Cos(*q)),
        Aux(k) => aux[*k].clone(),
        Add(a, b) => build(a, aux).add(&build(b, aux)),
        Sub(a, b) => build(a, aux).sub(&build(b, aux)),
        Mul(a, b) => build(a, aux).mul(&build(b, aux)),
        Neg(a) => build(a, aux).neg(),
        Pow(a, n) => build(a, aux).pow(*n),
        Scale(k, a) => build(a, aux).scale(&Coef::from_f64(*k).unwrap()),
    }
}

/// A context with the trees `defs` as named quantities, and the expression of each name.
fn context(defs: &[Tree]) -> (Context, Vec<Expr>) {
    let mut ctx = Context::new();
    let mut names = Vec::new();
    for (k, d) in defs.iter().enumerate() {
        let e = build(d, &names);
        names.push(ctx.define(format!("q{k}"), e));
    }
    (ctx, names)
}

/// Crude upper bound of the number of terms of the expanded tree, to keep random cases
/// small enough to expand.
fn size(t: &Tree, aux: &[f64]) -> f64 {
    match t {
        Int(_) | Float(_) | Sym(_) => 1.0,
        Sin(_) | Cos(_) => 2.0,
        // Unexpanded, a name is one symbol.
        Aux(k) => aux.get(*k).copied().unwrap_or(1.0),
        Add(a, b) | Sub(a, b) => size(a, aux) + size(b, aux),
        Mul(a, b) => size(a, aux) * size(b, aux),
        Neg(a) | Scale(_, a) => size(a, aux),
        Pow(a, n) => size(a, aux).powi(*n as i32),
    }
}

fn sizes(defs: &[Tree]) -> Vec<f64> {
    let mut out = Vec::new();
    for d in defs {
        let s = size(d, &out);
        out.push(s);
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Random points: a value for every plain symbol.

const N_FORCE_POINTS: u16 = 3;
const N_VALUES: usize = 18 + 1 + 3 + 6 + 3 * N_FORCE_POINTS as usize + 1;

fn slot(s: Symbol) -> usize {
    match s {
        Symbol::Coordinate(i) => i as usize,
        Symbol::Rate(i) => 6 + i as usize,
        Symbol::Acceleration(i) => 12 + i as usize,
        Symbol::Mass => 18,
        Symbol::FirstMoment(i) => 19 + i as usize,
        Symbol::Inertia(i) => 22 + i as usize,
        Symbol::Force(p, a) => 28 + 3 * p as usize + a as usize,
        Symbol::Gravity => 28 + 3 * N_FORCE_POINTS as usize,
        other => panic!("{other:?} is not a plain symbol"),
    }
}

#[derive(Clone, Debug)]
struct Point(Vec<f64>);

impl Point {
    fn plain(&self, s: Symbol) -> f64 {
        self.0[slot(s)]
    }
    /// Values of every non-auxiliary symbol for `Expr::eval`, `Context::eval`, `Program::run`.
    fn value(&self, s: Symbol) -> f64 {
        match s {
            Symbol::Sin(q) => self.plain(Symbol::Coordinate(q)).sin(),
            Symbol::Cos(q) => self.plain(Symbol::Coordinate(q)).cos(),
            other => self.plain(other),
        }
    }
    fn bound(&self, s: Symbol) -> f64 {
        match s {
            Symbol::Sin(_) | Symbol::Cos(_) => 1.0,
            other => self.plain(other).abs(),
        }
    }
}

fn point() -> impl Strategy<Value = Point> {
    prop::collection::vec(-2.0f64..2.0, N_VALUES).prop_map(Point)
}

/// Sum of |coefficient * monomial| of an expression without names: the scale of the rounding
/// error of evaluating it (the trigonometric rewrite can make this exceed the tree's bound).
fn term_bound(e: &Expr, p: &Point) -> f64 {
    e.terms()
        .iter()
        .map(|(m, c)| m.0.iter().fold(c.to_f64().abs(), |a, &(s, k)| a * p.bound(s).powi(k as i32)))
        .sum()
}

// ---------------------------------------------------------------------------------------------
// Strategies.

fn plain_symbol() -> impl Strategy<Value = Symbol> {
    // Weighted toward the angles and their rates, so that symbols recur within a tree.
    prop_oneof![
        6 => (3u8..6).prop_map(Symbol::Coordinate),
        1 => (0u8..3).prop_map(Symbol::Coordinate),
        4 => (3u8..6).prop_map(Symbol::Rate),
        1 => (0u8..3).prop_map(Symbol::Rate),
        1 => (0u8..6).prop_map(Symbol::Acceleration),
        1 => Just(Symbol::Mass),
        1 => (0u8..3).prop_map(Symbol::FirstMoment),
        1 => (0u8..6).prop_map(Symbol::Inertia),
        1 => (0..N_FORCE_POINTS, 0u8..3).prop_map(|(p, a)| Symbol::Force(p, a)),
        1 => Just(Symbol::Gravity),
    ]
}

/// The plain symbols a tree depends on (a coordinate also through its sin and cos).
fn occurring(t: &Tree, out: &mut Vec<Symbol>) {
    match t {
        Sym(s) => out.push(*s),
        Sin(q) | Cos(q) => out.push(Symbol::Coordinate(*q)),
        Add(a, b) | Sub(a, b) | Mul(a, b) => {
            occurring(a, out);
            occurring(b, out);
        }
        Neg(a) | Pow(a, _) | Scale(_, a) => occurring(a, out),
        Int(_) | Float(_) | Aux(_) => {}
    }
}

/// A symbol that occurs in one of the trees (picked by `index`), else alpha.
fn some_occurring(trees: &[&Tree], index: prop::sample::Index) -> Symbol {
    let mut all = Vec::new();
    for t in trees {
        occurring(t, &mut all);
    }
    all.sort();
    all.dedup();
    if all.is_empty() {
        Symbol::Coordinate(3)
    } else {
        *index.get(&all)
    }
}

fn float() -> impl Strategy<Value = f64> {
    prop_oneof![-3.0f64..3.0, Just(0.1), Just(1.0 / 3.0), Just(-2.5e-3), Just(0.5), Just(1e-7),]
}

/// Trees over the plain symbols, sin/cos of coordinates (mostly the angles, a few of the
/// same angle so that the identity matters) and the names `0..n_aux`.
fn tree(n_aux: usize) -> impl Strategy<Value = Tree> {
    tree_max(n_aux, 3000.0)
}

/// As [`tree`], with at most about `max_terms` terms when expanded.
fn tree_max(n_aux: usize, max_terms: f64) -> impl Strategy<Value = Tree> {
    let angle = prop_oneof![4 => 3u8..6, 1 => 0u8..6];
    let mut leaves: Vec<(u32, BoxedStrategy<Tree>)> = vec![
        (2, (-4i64..5).prop_map(Int).boxed()),
        (1, float().prop_map(Float).boxed()),
        (4, plain_symbol().prop_map(Sym).boxed()),
        (3, angle.clone().prop_map(Sin).boxed()),
        (3, angle.prop_map(Cos).boxed()),
    ];
    if n_aux > 0 {
        leaves.push((3, (0..n_aux).prop_map(Aux).boxed()));
    }
    let leaf = prop::strategy::Union::new_weighted(leaves);
    let small =
        prop_oneof![leaf.clone(), (leaf.clone(), leaf.clone()).prop_map(|(a, b)| add(a, b))];
    let pow_base = small.clone();
    let recursive = leaf.prop_recursive(4, 32, 2, move |inner| {
        prop_oneof![
            3 => (inner.clone(), inner.clone()).prop_map(|(a, b)| add(a, b)),
            2 => (inner.clone(), inner.clone()).prop_map(|(a, b)| sub(a, b)),
            4 => (inner.clone(), inner.clone()).prop_map(|(a, b)| mul(a, b)),
            1 => inner.clone().prop_map(|a| Neg(Box::new(a))),
            2 => (pow_base.clone(), 0u32..5).prop_map(|(a, n)| pow(a, n)),
            1 => (float(), inner.clone()).prop_map(|(k, a)| Scale(k, Box::new(a))),
        ]
    });
    // The top combines two to four such trees, so that few cases are trivial.
    (recursive.clone(), prop::collection::vec((0u8..3, recursive), 1..4))
        .prop_map(|(first, rest)| {
            rest.into_iter().fold(first, |acc, (op, t)| match op {
                0 => add(acc, t),
                1 => sub(acc, t),
                _ => mul(acc, t),
            })
        })
        .prop_filter("expansion too large", move |t| size(t, &[]) <= max_terms)
}

/// `n` named quantities (each may use the earlier ones), then `outputs` trees using them.
fn with_context(
    n: std::ops::Range<usize>,
    outputs: std::ops::Range<usize>,
) -> impl Strategy<Value = (Vec<Tree>, Vec<Tree>)> {
    n.prop_flat_map(move |n| {
        let defs: Vec<BoxedStrategy<Tree>> = (0..n).map(|k| tree_max(k, 200.0).boxed()).collect();
        (defs, prop::collection::vec(tree_max(n, 200.0), outputs.clone()))
    })
    .prop_filter("expansion too large", |(defs, outs)| {
        let s = sizes(defs);
        s.iter().all(|&x| x <= 2000.0) && outs.iter().all(|t| size(t, &s) <= 4000.0)
    })
}

/// Rewrites a tree into a different tree for the same function, using identities only:
/// commuting sums and products, sin^2 + cos^2 = 1 (as a factor and as a vanishing term),
/// a - b = a + (-b), x^n = x x^(n-1), -(-x) = x. `seed` picks the rewrites.
fn rewrite(t: &Tree, seed: &mut u64) -> Tree {
    fn pick(seed: &mut u64, n: u64) -> u64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (*seed >> 33) % n
    }
    let angle = 3 + pick(seed, 3) as u8;
    let one = || add(pow(Sin(angle), 2), pow(Cos(angle), 2));
    let choice = pick(seed, 6);
    let t = match t {
        Add(a, b) if choice < 3 => add(rewrite(b, seed), rewrite(a, seed)),
        Mul(a, b) if choice < 3 => mul(rewrite(b, seed), rewrite(a, seed)),
        Sub(a, b) if choice < 2 => add(rewrite(a, seed), Neg(Box::new(rewrite(b, seed)))),
        Pow(a, n) if *n > 0 && choice < 3 => mul(rewrite(a, seed), pow(rewrite(a, seed), n - 1)),
        Add(a, b) => add(rewrite(a, seed), rewrite(b, seed)),
        Sub(a, b) => sub(rewrite(a, seed), rewrite(b, seed)),
        Mul(a, b) => mul(rewrite(a, seed), rewrite(b, seed)),
        Neg(a) => Neg(Box::new(rewrite(a, seed))),
        Pow(a, n) => pow(rewrite(a, seed), *n),
        Scale(k, a) => Scale(*k, Box::new(rewrite(a, seed))),
        leaf => leaf.clone(),
    };
    match pick(seed, 8) {
        0 => mul(t, one()),
        1 => add(t, mul(Sym(Symbol::Mass), sub(one(), Int(1)))),
        2 => Neg(Box::new(Neg(Box::new(t)))),
        _ => t,
    }
}

/// The invariants of the canonical form: terms strictly increasing, no zero coefficient,
/// each monomial strictly increasing in its symbols with positive exponents, no cosine with
/// an exponent above 1, and no names left after expansion (when `expanded`).
fn assert_canonical(e: &Expr, expanded: bool) {
    let terms = e.terms();
    for w in terms.windows(2) {
        assert!(w[0].0 < w[1].0, "terms not strictly sorted: {e}");
    }
    for (m, c) in terms {
        assert!(!c.is_zero(), "zero coefficient in {e}");
        for w in m.0.windows(2) {
            assert!(w[0].0 < w[1].0, "monomial factors not strictly sorted in {e}");
        }
        for &(s, k) in &m.0 {
            assert!(k >= 1, "zero exponent in {e}");
            assert!(!(matches!(s, Symbol::Cos(_)) && k >= 2), "cos^{k} survives in {e}");
            assert!(!(expanded && matches!(s, Symbol::Aux(_))), "name survives expansion: {e}");
        }
    }
}

fn assert_close(what: &str, got: f64, want: f64, scale: f64, rel: f64) {
    let tol = rel * (1.0 + scale);
    assert!(
        (got - want).abs() <= tol,
        "{what}: got {got:e}, want {want:e}, difference {:e} > tolerance {tol:e}",
        got - want
    );
}

// ---------------------------------------------------------------------------------------------
// Properties.

proptest! {
    // 256 cases unless PROPTEST_CASES says otherwise (about 45 s in a debug build).
    #![proptest_config(ProptestConfig {
        // Relative to the package directory, where `cargo test` runs.
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "tests/cas_properties.proptest-regressions",
        ))),
        ..ProptestConfig::default()
    })]

    /// A sum of many expressions at once is their sum one by one, in any order, and canonical.
    #[test]
    fn a_sum_at_once_is_the_sum_one_by_one(ts in proptest::collection::vec(tree_max(0, 20.0), 0..8)) {
        let parts: Vec<Expr> = ts.iter().map(|t| build(t, &[])).collect();
        let one_by_one = parts.iter().fold(Expr::zero(), |acc, e| acc.add(e));
        let at_once = Expr::sum(&parts);
        assert_canonical(&at_once, true);
        prop_assert_eq!(&at_once, &one_by_one);
        prop_assert_eq!(Expr::sum(parts.iter().rev()), one_by_one);
    }

    /// The normal form has the tree's value and is canonical.
    #[test]
    fn normal_form_preserves_value(t in tree(0), p in point()) {
        let e = build(&t, &[]);
        assert_canonical(&e, true);
        let want = eval(&t, &|s| p.plain(s), &[]);
        let bound = eval(&t, &|s| Bound { v: p.plain(s).abs(), d: 0.0 }, &[]).v;
        let got = e.eval(&|s| p.value(s));
        assert_close("value", got, want, bound + term_bound(&e, &p), 1e-12);
    }

    /// Equal functions are equal data: a tree and a rewriting of it by identities (commuted
    /// sums and products, factors and terms built from sin^2 + cos^2 = 1, ...).
    #[test]
    fn rewritten_trees_have_identical_normal_forms(t in tree(0), mut seed in any::<u64>()) {
        let r = rewrite(&t, &mut seed);
        let (a, b) = (build(&t, &[]), build(&r, &[]));
        prop_assert_eq!(&a, &b, "tree {:?}\nrewritten {:?}", t, r);
        prop_assert!(a.sub(&b).is_zero());
    }

    /// Textbook identities with trigonometric factors, each built two ways.
    #[test]
    fn identities_with_trigonometric_factors(
        a in tree_max(0, 20.0), b in tree_max(0, 20.0), q in 3u8..6, r in 3u8..6,
    ) {
        let (s, c) = (Sin(q), Cos(q));
        let one = add(pow(s.clone(), 2), pow(c.clone(), 2));
        let e = |t: &Tree| build(t, &[]);
        // (s^2 + c^2) p = p, and c^2 p + s^2 p = p.
        prop_assert_eq!(e(&mul(one.clone(), a.clone())), e(&a));
        prop_assert_eq!(
            e(&add(mul(pow(c.clone(), 2), a.clone()), mul(a.clone(), pow(s.clone(), 2)))),
            e(&a)
        );
        // (a c + b s)^2 = a^2 c^2 + 2 a b s c + b^2 s^2.
        let (ac, bs) = (mul(a.clone(), c.clone()), mul(b.clone(), s.clone()));
        let square = pow(add(ac.clone(), bs.clone()), 2);
        let expanded = add(
            add(pow(ac.clone(), 2), Scale(2.0, Box::new(mul(ac, bs.clone())))),
            pow(bs, 2),
        );
        prop_assert_eq!(e(&square), e(&expanded));
        // cos(2q)^2 + sin(2q)^2 = 1 with cos 2q = c^2 - s^2, sin 2q = 2 s c.
        let cos2 = sub(pow(c.clone(), 2), pow(s.clone(), 2));
        let sin2 = Scale(2.0, Box::new(mul(s.clone(), c.clone())));
        prop_assert_eq!(e(&add(pow(cos2.clone(), 2), pow(sin2, 2))), Expr::int(1));
        // cos 2q = 1 - 2 s^2 = 2 c^2 - 1; c^3 = c - c s^2.
        prop_assert_eq!(e(&cos2), e(&sub(Int(1), Scale(2.0, Box::new(pow(s.clone(), 2))))));
        prop_assert_eq!(e(&cos2), e(&sub(Scale(2.0, Box::new(pow(c.clone(), 2))), Int(1))));
        prop_assert_eq!(e(&pow(c.clone(), 3)), e(&sub(c.clone(), mul(c.clone(), pow(s.clone(), 2)))));
        // sin(q + r)^2 + cos(q + r)^2 = 1 for two angles (the same one when q == r).
        let (s2, c2) = (Sin(r), Cos(r));
        let sin_sum = add(mul(s.clone(), c2.clone()), mul(c.clone(), s2.clone()));
        let cos_sum = sub(mul(c, c2), mul(s, s2));
        prop_assert_eq!(e(&add(pow(sin_sum, 2), pow(cos_sum, 2))), Expr::int(1));
        // And a function that differs is different data.
        prop_assert_ne!(e(&add(a.clone(), Float(1e-7))), e(&a));
        prop_assert_ne!(e(&add(a.clone(), pow(Sin(q), 2))), e(&add(a, pow(Cos(q), 2))));
    }

    /// Substituting a plain symbol by an expression has the value of the tree evaluated with
    /// that expression's value for the symbol (sin and cos keep the point's coordinates:
    /// they are symbols of their own).
    #[test]
    fn substitution_preserves_value(
        (t, r, s) in (tree_max(0, 500.0), tree_max(0, 20.0), any::<prop::sample::Index>())
            .prop_map(|(t, r, index)| { let s = some_occurring(&[&t], index); (t, r, s) })
            .prop_filter("expansion too large", |(t, r, s)| size(&replace(t, *s, r), &[]) <= 4000.0),
        p in point(),
    ) {
        let replacement = build(&r, &[]);
        let e = build(&t, &[]).substitute(&|x| (x == s).then(|| replacement.clone()));
        assert_canonical(&e, true);
        prop_assert!(!e.contains(|x| x == s) || replacement.contains(|x| x == s));
        let substituted = replace(&t, s, &r);
        let want = eval(&substituted, &|x| p.plain(x), &[]);
        let bound = eval(&substituted, &|x| Bound { v: p.plain(x).abs(), d: 0.0 }, &[]).v;
        let got = e.eval(&|x| p.value(x));
        assert_close("substituted value", got, want, bound + term_bound(&e, &p), 1e-11);
    }

    /// `Context::expand` removes every name and keeps the value; `Context::eval` gives the
    /// same value without expanding.
    #[test]
    fn context_expand_and_eval_preserve_value(
        (defs, outs) in with_context(1..5, 1..4), p in point(),
    ) {
        let (ctx, names) = context(&defs);
        for t in &outs {
            let e = build(t, &names);
            let want = eval_with_defs(t, &defs, &|s| p.plain(s));
            let bound = eval_with_defs(t, &defs, &|s| Bound { v: p.plain(s).abs(), d: 0.0 }).v;
            let expanded = ctx.expand(&e);
            assert_canonical(&expanded, true);
            // Expanding is the same as building the tree with the definitions inlined.
            let inlined: Vec<Expr> = defs.iter().fold(Vec::new(), |mut acc, d| {
                let x = build(d, &acc);
                acc.push(x);
                acc
            });
            prop_assert_eq!(&expanded, &build(t, &inlined));
            let scale = bound + term_bound(&expanded, &p);
            assert_close("expanded", expanded.eval(&|s| p.value(s)), want, scale, 1e-11);
            assert_close("Context::eval", ctx.eval(&e, &|s| p.value(s)), want, scale, 1e-11);
        }
    }

    /// A CSE program over several expressions (sharing names, a repeated output, a negated
    /// one and zero) computes each output's value.
    #[test]
    fn cse_program_preserves_value(
        (defs, outs) in with_context(0..5, 1..6), p in point(),
    ) {
        let (ctx, names) = context(&defs);
        let mut trees = outs.clone();
        trees.push(outs[0].clone());
        trees.push(Neg(Box::new(outs[0].clone())));
        trees.push(Int(0));
        trees.push(sub(outs[0].clone(), outs[0].clone()));
        let exprs: Vec<Expr> = trees.iter().map(|t| build(t, &names)).collect();
        let mut b = Builder::new(&ctx);
        for (k, e) in exprs.iter().enumerate() {
            b.output(Output::Position(k as u16, (k % 3) as u8), e);
        }
        let program = b.finish();

        // Well formed: operands precede their use, inputs are plain symbols or sin/cos.
        for (i, ins) in program.instructions.iter().enumerate() {
            match *ins {
                Instruction::Add(a, b) | Instruction::Sub(a, b) | Instruction::Mul(a, b) => {
                    prop_assert!((a as usize) < i && (b as usize) < i);
                }
                Instruction::Neg(a) => prop_assert!((a as usize) < i),
                Instruction::Input(s) => prop_assert!(!matches!(s, Symbol::Aux(_))),
                Instruction::Constant(bits) => prop_assert!(f64::from_bits(bits).is_finite()),
            }
        }
        let kinds: Vec<Output> = program.outputs.iter().map(|o| o.0).collect();
        let wanted: Vec<Output> =
            (0..exprs.len()).map(|k| Output::Position(k as u16, (k % 3) as u8)).collect();
        prop_assert_eq!(kinds, wanted);

        let mut registers = Vec::new();
        program.run(&|s| p.value(s), &mut registers);
        prop_assert_eq!(registers.len(), program.instructions.len());
        for (k, (t, e)) in trees.iter().zip(&exprs).enumerate() {
            let got = registers[program.outputs[k].1 as usize];
            let want = eval_with_defs(t, &defs, &|s| p.plain(s));
            let bound = eval_with_defs(t, &defs, &|s| Bound { v: p.plain(s).abs(), d: 0.0 }).v;
            let scale = bound + term_bound(&ctx.expand(e), &p);
            assert_close(&format!("output {k} vs tree"), got, want, scale, 1e-11);
            assert_close(&format!("output {k} vs Context::eval"), got, ctx.eval(e, &|s| p.value(s)), scale, 1e-11);
        }
        let n = outs.len();
        prop_assert_eq!(registers[program.outputs[n + 2].1 as usize], 0.0);
        prop_assert_eq!(registers[program.outputs[n + 3].1 as usize], 0.0);
        prop_assert_eq!(
            registers[program.outputs[n].1 as usize],
            registers[program.outputs[0].1 as usize]
        );
        prop_assert_eq!(
            registers[program.outputs[n + 1].1 as usize],
            -registers[program.outputs[0].1 as usize]
        );
    }

    /// d/ds by `diff::partial` (through names, by the chain rule) agrees with dual numbers
    /// exactly and with a central finite difference of the tree.
    #[test]
    fn partial_derivatives_agree_with_duals_and_differences(
        (defs, outs) in with_context(0..4, 1..4), index in any::<prop::sample::Index>(),
        p in point(),
    ) {
        let (ctx, names) = context(&defs);
        let s = some_occurring(&defs.iter().chain(&outs).collect::<Vec<_>>(), index);
        // One `Partial` for all outputs: its cache of the names' derivatives is shared.
        let mut d = Partial::new(&ctx, s);
        for t in &outs {
            let e = build(t, &names);
            let de = d.of(&e);
            prop_assert_eq!(&de, &partial(&ctx, &e, s));
            let got = ctx.eval(&de, &|x| p.value(x));
            let dual = eval_with_defs(t, &defs, &|x| Dual {
                v: p.plain(x),
                d: if x == s { 1.0 } else { 0.0 },
            });
            let bound = eval_with_defs(t, &defs, &|x| Bound {
                v: p.plain(x).abs(),
                d: if x == s { 1.0 } else { 0.0 },
            });
            let scale = bound.d + term_bound(&ctx.expand(&de), &p);
            assert_close("d/ds vs dual", got, dual.d, scale, 1e-11);
            // Finite difference: independent of the dual-number code.
            let h = 1e-5;
            let at = |delta: f64| {
                eval_with_defs(t, &defs, &|x| p.plain(x) + if x == s { delta } else { 0.0 })
            };
            let fd = (at(h) - at(-h)) / (2.0 * h);
            assert_close("d/ds vs central difference", got, fd, bound.v + bound.d, 1e-5);
        }
    }

    /// The total time derivative: along y(t) = y + y' t + y'' t^2 / 2 (accelerations
    /// constant, parameters and forces constant), through names.
    #[test]
    fn time_derivative_agrees_with_duals_and_differences(
        (defs, outs) in with_context(0..4, 1..3), p in point(),
    ) {
        let (ctx, names) = context(&defs);
        let rate = |x: Symbol| match x {
            Symbol::Coordinate(i) => p.plain(Symbol::Rate(i)),
            Symbol::Rate(i) => p.plain(Symbol::Acceleration(i)),
            _ => 0.0,
        };
        for t in &outs {
            let e = build(t, &names);
            let de = time_derivative(&ctx, &e);
            let got = ctx.eval(&de, &|x| p.value(x));
            let dual = eval_with_defs(t, &defs, &|x| Dual { v: p.plain(x), d: rate(x) });
            let bound = eval_with_defs(t, &defs, &|x| Bound { v: p.plain(x).abs(), d: rate(x).abs() });
            let scale = bound.d + term_bound(&ctx.expand(&de), &p);
            assert_close("d/dt vs dual", got, dual.d, scale, 1e-11);
            let h = 1e-5;
            let at = |time: f64| {
                eval_with_defs(t, &defs, &|x| match x {
                    Symbol::Coordinate(i) => {
                        p.plain(x)
                            + p.plain(Symbol::Rate(i)) * time
                            + 0.5 * p.plain(Symbol::Acceleration(i)) * time * time
                    }
                    Symbol::Rate(i) => p.plain(x) + p.plain(Symbol::Acceleration(i)) * time,
                    _ => p.plain(x),
                })
            };
            let fd = (at(h) - at(-h)) / (2.0 * h);
            assert_close("d/dt vs central difference", got, fd, bound.v + bound.d, 1e-5);
        }
    }
}

/// The dual numbers and bounds themselves, on functions with known derivatives, so that the
/// reference is not wrong in the same way as the CAS.
#[test]
fn reference_evaluators_are_right() {
    let x = Symbol::Coordinate(3);
    // f = x^3 sin(x) - 2 cos(x), f' = 3 x^2 sin x + x^3 cos x + 2 sin x.
    let t = sub(mul(pow(Sym(x), 3), Sin(3)), Scale(2.0, Box::new(Cos(3))));
    for v in [-1.3, 0.0, 0.4, 2.0] {
        let dual = eval(&t, &|_| Dual { v, d: 1.0 }, &[]);
        let f = v * v * v * v.sin() - 2.0 * v.cos();
        let df = 3.0 * v * v * v.sin() + v * v * v * v.cos() + 2.0 * v.sin();
        assert!((dual.v - f).abs() < 1e-14 && (dual.d - df).abs() < 1e-13, "{v}: {dual:?}");
        assert_eq!(eval(&t, &|_| v, &[]), dual.v);
    }
    // A name used twice: q0 = x + 1, f = q0 * q0, f' = 2 (x + 1).
    let defs = [add(Sym(x), Int(1))];
    let f = eval_with_defs(&mul(Aux(0), Aux(0)), &defs, &|_| Dual { v: 0.5, d: 1.0 });
    assert_eq!((f.v, f.d), (2.25, 3.0));
    // And the CAS agrees on the same example (both through the name and expanded).
    let (ctx, names) = context(&defs);
    let e = build(&mul(Aux(0), Aux(0)), &names);
    assert!(matches!(e.symbols()[..], [Symbol::Aux(0)]), "the square is of the name: {e}");
    let de = partial(&ctx, &e, x);
    assert_eq!(ctx.expand(&de), Expr::symbol(x).scale(&Coef::int(2)).add(&Expr::int(2)));
}
