//! Differentiation: partial derivatives and the total time derivative.
//!
//! The chain rule runs through named quantities ([`Symbol::Aux`]): their derivatives are
//! computed from their definitions once and cached, so a derivation can name what it likes
//! and still differentiate. To differentiate many expressions, keep one [`Partial`] or
//! [`TimeDerivative`] and its cache.

use crate::coef::Coef;
use crate::expr::{Context, Expr, Monomial, Symbol};

/// The derivative of one factor: zero, another expression, or (for a named quantity) the
/// cached derivative of its definition.
enum Factor<'e> {
    Zero,
    Owned(Expr),
    Cached(&'e Expr),
}

/// Adds the terms of d(c * m)/dx to `out`, with `derivative(s)` the derivative of each
/// symbol (the product rule: one term per factor whose derivative is not zero).
fn product_rule<'e>(
    m: &Monomial,
    c: &Coef,
    out: &mut Vec<(Monomial, Coef)>,
    derivative: &mut impl FnMut(Symbol) -> Factor<'e>,
) {
    for (k, &(s, exp)) in m.0.iter().enumerate() {
        let ds = match derivative(s) {
            Factor::Zero => continue,
            Factor::Owned(e) => std::borrow::Cow::Owned(e),
            Factor::Cached(e) => std::borrow::Cow::Borrowed(e),
        };
        // d(s^exp * rest) = exp s^(exp-1) ds * rest
        let mut rest = m.0.clone();
        if exp == 1 {
            rest.remove(k);
        } else {
            rest[k].1 = exp - 1;
        }
        let rest = Monomial(rest);
        let scaled = c.scale(exp as i64);
        for (dm, dc) in ds.terms() {
            out.push((rest.mul(dm), &scaled * dc));
        }
    }
}

/// A derivative operator that keeps the derivative of each named quantity (`Symbol::Aux`)
/// once computed: [`Partial`] and [`TimeDerivative`].
trait CachedDerivative {
    fn context(&self) -> &Context;
    fn aux_cache(&mut self) -> &mut Vec<Option<Expr>>;
    fn of(&mut self, e: &Expr) -> Expr;
}

/// Makes sure the derivatives of the named quantities in `e` are cached (each is derived
/// from its definition, which may name further quantities, before `e` itself).
fn cache_aux_derivatives(d: &mut impl CachedDerivative, e: &Expr) {
    for s in e.symbols() {
        if let Symbol::Aux(n) = s {
            if d.aux_cache()[n as usize].is_none() {
                let definition = d.context().definition(n).clone();
                let derivative = d.of(&definition);
                d.aux_cache()[n as usize] = Some(derivative);
            }
        }
    }
}

/// Partial derivatives with respect to a fixed symbol, with a cache for named quantities.
pub struct Partial<'a> {
    context: &'a Context,
    with_respect_to: Symbol,
    aux_cache: Vec<Option<Expr>>,
}

impl<'a> Partial<'a> {
    /// Prepares d/d`with_respect_to` in `context`.
    ///
    /// For a coordinate q_i, sin(q_i) and cos(q_i) are differentiated too
    /// (d sin q = cos q, d cos q = -sin q).
    pub fn new(context: &'a Context, with_respect_to: Symbol) -> Partial<'a> {
        Partial { context, with_respect_to, aux_cache: vec![None; context.definitions().len()] }
    }

    /// d e / d(with_respect_to).
    pub fn of(&mut self, e: &Expr) -> Expr {
        cache_aux_derivatives(self, e);
        let w = self.with_respect_to;
        let cache = &self.aux_cache;
        let mut derivative = |s: Symbol| match s {
            _ if s == w => Factor::Owned(Expr::int(1)),
            Symbol::Sin(q) if w == Symbol::Coordinate(q) => {
                Factor::Owned(Expr::symbol(Symbol::Cos(q)))
            }
            Symbol::Cos(q) if w == Symbol::Coordinate(q) => {
                Factor::Owned(Expr::symbol(Symbol::Sin(q)).neg())
            }
            Symbol::Aux(n) => match &cache[n as usize] {
                Some(d) if !d.is_zero() => Factor::Cached(d),
                _ => Factor::Zero,
            },
            _ => Factor::Zero,
        };
        let mut out = Vec::new();
        for (m, c) in e.terms() {
            product_rule(m, c, &mut out, &mut derivative);
        }
        Expr::from_terms(out)
    }
}

impl CachedDerivative for Partial<'_> {
    fn context(&self) -> &Context {
        self.context
    }
    fn aux_cache(&mut self) -> &mut Vec<Option<Expr>> {
        &mut self.aux_cache
    }
    fn of(&mut self, e: &Expr) -> Expr {
        Partial::of(self, e)
    }
}

/// Partial derivative d e / d s.
pub fn partial(context: &Context, e: &Expr, s: Symbol) -> Expr {
    Partial::new(context, s).of(e)
}

/// Total time derivatives, with a cache for named quantities.
///
/// d/dt = sum over coordinates of q_i' d/dq_i + q_i'' d/dq_i', computed in one pass over
/// each expression: d q_i = q_i', d sin q_i = cos q_i q_i', d cos q_i = -sin q_i q_i',
/// d q_i' = q_i''. Parameters and forces are constant in time (forces never need
/// differentiating), and so are accelerations (no d/dq_i'' term).
pub struct TimeDerivative<'a> {
    context: &'a Context,
    aux_cache: Vec<Option<Expr>>,
}

impl<'a> TimeDerivative<'a> {
    /// Prepares d/dt in `context`.
    pub fn new(context: &'a Context) -> TimeDerivative<'a> {
        TimeDerivative { context, aux_cache: vec![None; context.definitions().len()] }
    }

    /// d e / dt.
    pub fn of(&mut self, e: &Expr) -> Expr {
        cache_aux_derivatives(self, e);
        let cache = &self.aux_cache;
        let product = |a: Symbol, b: Symbol| {
            let (a, b) = if a <= b { (a, b) } else { (b, a) };
            Expr::from_terms(vec![(Monomial(vec![(a, 1), (b, 1)]), Coef::one())])
        };
        let mut derivative = |s: Symbol| match s {
            Symbol::Coordinate(q) => Factor::Owned(Expr::symbol(Symbol::Rate(q))),
            Symbol::Sin(q) => Factor::Owned(product(Symbol::Cos(q), Symbol::Rate(q))),
            Symbol::Cos(q) => Factor::Owned(product(Symbol::Sin(q), Symbol::Rate(q)).neg()),
            Symbol::Rate(q) => Factor::Owned(Expr::symbol(Symbol::Acceleration(q))),
            Symbol::Aux(n) => match &cache[n as usize] {
                Some(d) if !d.is_zero() => Factor::Cached(d),
                _ => Factor::Zero,
            },
            _ => Factor::Zero,
        };
        let mut out = Vec::new();
        for (m, c) in e.terms() {
            product_rule(m, c, &mut out, &mut derivative);
        }
        Expr::from_terms(out)
    }
}

impl CachedDerivative for TimeDerivative<'_> {
    fn context(&self) -> &Context {
        self.context
    }
    fn aux_cache(&mut self) -> &mut Vec<Option<Expr>> {
        &mut self.aux_cache
    }
    fn of(&mut self, e: &Expr) -> Expr {
        TimeDerivative::of(self, e)
    }
}

/// Total time derivative: sum over coordinates of (d e/d q_i) q_i' + (d e/d q_i') q_i''.
/// Parameters and forces are constant in time; forces never need differentiating.
pub fn time_derivative(context: &Context, e: &Expr) -> Expr {
    TimeDerivative::new(context).of(e)
}
