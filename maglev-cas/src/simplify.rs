//! Simplification: the normal form's trigonometric rule and the paper's small-angle
//! approximation.
//!
//! The only identity the derivation needs is sin^2 + cos^2 = 1 for each coordinate. It is
//! applied as the rewrite cos(q)^2 -> 1 - sin(q)^2 until no cosine has an exponent above 1.
//! The monomials sin(q)^k cos(q)^e (e in {0, 1}) are linearly independent functions of q,
//! so the rewritten polynomial is unique: equal functions have equal normal forms.

use crate::coef::Coef;
use crate::expr::{Expr, Monomial, Symbol};

/// Applies cos^2 = 1 - sin^2 to one term and hands the resulting terms to `sink`.
pub fn reduce_term(m: Monomial, c: Coef, sink: &mut impl FnMut(Monomial, Coef)) {
    let high_cos = m.0.iter().position(|&(s, e)| matches!(s, Symbol::Cos(_)) && e >= 2);
    let Some(k) = high_cos else {
        sink(m, c);
        return;
    };
    let (cos, e) = m.0[k];
    let Symbol::Cos(q) = cos else { unreachable!() };
    let mut rest = m.0.clone();
    if e == 2 {
        rest.remove(k);
    } else {
        rest[k].1 = e - 2;
    }
    let rest = Monomial(rest);
    let with_sin2 = rest.mul(&Monomial(vec![(Symbol::Sin(q), 2)]));
    reduce_term(rest, c.clone(), sink);
    reduce_term(with_sin2, -&c, sink);
}

/// The paper's small-angle approximation (section III.A): sin(a) = a, cos(a) = 1 for the
/// coordinates in `angles` (alpha and beta are coordinates 3 and 4).
pub fn small_angle(e: &Expr, angles: &[u8]) -> Expr {
    e.substitute(&|s| match s {
        Symbol::Sin(q) if angles.contains(&q) => Some(Expr::symbol(Symbol::Coordinate(q))),
        Symbol::Cos(q) if angles.contains(&q) => Some(Expr::int(1)),
        _ => None,
    })
}
