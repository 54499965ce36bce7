//! Differentiation: partial derivatives and the total time derivative.
//!
//! The chain rule runs through named quantities ([`Symbol::Aux`]): their derivatives are
//! computed from their definitions once and cached, so a derivation can name what it likes
//! and still differentiate.

use std::collections::HashMap;

use crate::expr::{Context, Expr, Monomial, Symbol};

/// Partial derivatives with respect to a fixed symbol, with a cache for named quantities.
pub struct Partial<'a> {
    context: &'a Context,
    with_respect_to: Symbol,
    aux_cache: HashMap<u32, Expr>,
}

impl<'a> Partial<'a> {
    /// Prepares d/d`with_respect_to` in `context`.
    ///
    /// For a coordinate q_i, sin(q_i) and cos(q_i) are differentiated too
    /// (d sin q = cos q, d cos q = -sin q).
    pub fn new(context: &'a Context, with_respect_to: Symbol) -> Partial<'a> {
        Partial { context, with_respect_to, aux_cache: HashMap::new() }
    }

    /// Derivative of one symbol (not through names).
    fn symbol(&mut self, s: Symbol) -> Expr {
        let w = self.with_respect_to;
        match s {
            _ if s == w => Expr::int(1),
            Symbol::Sin(q) if w == Symbol::Coordinate(q) => Expr::symbol(Symbol::Cos(q)),
            Symbol::Cos(q) if w == Symbol::Coordinate(q) => Expr::symbol(Symbol::Sin(q)).neg(),
            Symbol::Aux(n) => {
                if let Some(d) = self.aux_cache.get(&n) {
                    return d.clone();
                }
                let def = self.context.definition(n).clone();
                let d = self.of(&def);
                self.aux_cache.insert(n, d.clone());
                d
            }
            _ => Expr::zero(),
        }
    }

    /// d e / d(with_respect_to).
    pub fn of(&mut self, e: &Expr) -> Expr {
        let mut acc = Expr::zero();
        for (m, c) in e.terms() {
            for (k, &(s, exp)) in m.0.iter().enumerate() {
                let ds = self.symbol(s);
                if ds.is_zero() {
                    continue;
                }
                // d(s^exp * rest) = exp s^(exp-1) ds * rest
                let mut rest = m.0.clone();
                if exp == 1 {
                    rest.remove(k);
                } else {
                    rest[k].1 = exp - 1;
                }
                let factor = Expr::from_terms(vec![(Monomial(rest), c.scale(exp as i64))]);
                acc = acc.add(&factor.mul(&ds));
            }
        }
        acc
    }
}

/// Partial derivative d e / d s.
pub fn partial(context: &Context, e: &Expr, s: Symbol) -> Expr {
    Partial::new(context, s).of(e)
}

/// Total time derivative: sum over coordinates of (d e/d q_i) q_i' + (d e/d q_i') q_i''.
/// Parameters and forces are constant in time; forces never need differentiating.
pub fn time_derivative(context: &Context, e: &Expr) -> Expr {
    let mut acc = Expr::zero();
    for i in 0..6u8 {
        let dq = partial(context, e, Symbol::Coordinate(i));
        if !dq.is_zero() {
            acc = acc.add(&dq.mul(&Expr::symbol(Symbol::Rate(i))));
        }
        let dr = partial(context, e, Symbol::Rate(i));
        if !dr.is_zero() {
            acc = acc.add(&dr.mul(&Expr::symbol(Symbol::Acceleration(i))));
        }
    }
    acc
}
