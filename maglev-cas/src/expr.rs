//! Expressions: polynomials with exact coefficients in the symbols of the derivation.
//!
//! The derivation needs sums, products and integer powers of coordinates, rates,
//! accelerations, sin/cos of coordinates, inertial parameters and point forces, and nothing
//! else. An expression is therefore held in one canonical form: a sorted list of
//! (monomial, coefficient) terms, reduced modulo sin^2 + cos^2 = 1 (see [`crate::simplify`]).
//! Two expressions that are equal as functions (of independent symbols) are equal as data;
//! `==` is mathematical equality.
//!
//! Expanding everything would make the Newton-Euler terms needlessly large, so a derivation
//! may name an intermediate quantity (angular velocity, say) with [`Context::define`]; the
//! name is a symbol ([`Symbol::Aux`]) whose definition is kept in the [`Context`]. Derivatives
//! see through names by the chain rule, and [`Context::expand`] substitutes them back.

use std::fmt;

use crate::coef::Coef;

/// A symbol of the derivation.
///
/// The order of the variants is the order of monomial factors and so of the normal form.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Debug)]
pub enum Symbol {
    /// A named intermediate quantity, defined in a [`Context`].
    Aux(u32),
    /// sin of generalised coordinate `i` (3..6 are the angles alpha, beta, gamma).
    Sin(u8),
    /// cos of generalised coordinate `i`.
    Cos(u8),
    /// Generalised coordinate Y_i (paper eq. 1) \[m or rad\].
    Coordinate(u8),
    /// Rate Yd_i \[m/s or rad/s\].
    Rate(u8),
    /// Acceleration Ydd_i \[m/s^2 or rad/s^2\].
    Acceleration(u8),
    /// Total mass m \[kg\].
    Mass,
    /// First moment h_i about O, body axes \[kg m\].
    FirstMoment(u8),
    /// Inertia tensor entry about O, body axes \[kg m^2\]: 0..6 = xx, yy, zz, xy, xz, yz.
    Inertia(u8),
    /// Body-frame force component `axis` on point `point` \[N\].
    Force(u16, u8),
    /// Gravitational acceleration g0 \[m/s^2\].
    Gravity,
}

/// Index into [`Symbol::Inertia`] for tensor entry (i, j).
pub fn inertia_index(i: usize, j: usize) -> u8 {
    match (i.min(j), i.max(j)) {
        (0, 0) => 0,
        (1, 1) => 1,
        (2, 2) => 2,
        (0, 1) => 3,
        (0, 2) => 4,
        (1, 2) => 5,
        _ => panic!("inertia index ({i}, {j}) out of range"),
    }
}

impl Symbol {
    /// True for symbols that depend on time through the motion (coordinates and their
    /// trigonometric functions, rates, accelerations).
    pub fn is_kinematic(self) -> bool {
        matches!(
            self,
            Symbol::Sin(_)
                | Symbol::Cos(_)
                | Symbol::Coordinate(_)
                | Symbol::Rate(_)
                | Symbol::Acceleration(_)
        )
    }
}

impl fmt::Display for Symbol {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        const I: [&str; 6] = ["Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz"];
        // The vehicle's six by name, a tree's joint coordinates as q6, q7, ...
        let q = |i: u8| match i {
            0..6 => ["x", "y", "z", "alpha", "beta", "gamma"][i as usize].to_string(),
            _ => format!("q{i}"),
        };
        match *self {
            Symbol::Aux(n) => write!(f, "aux{n}"),
            Symbol::Sin(i) => write!(f, "sin({})", q(i)),
            Symbol::Cos(i) => write!(f, "cos({})", q(i)),
            Symbol::Coordinate(i) => write!(f, "{}", q(i)),
            Symbol::Rate(i) => write!(f, "{}'", q(i)),
            Symbol::Acceleration(i) => write!(f, "{}''", q(i)),
            Symbol::Mass => write!(f, "m"),
            Symbol::FirstMoment(i) => write!(f, "h{}", i + 1),
            Symbol::Inertia(i) => write!(f, "{}", I[i as usize]),
            Symbol::Force(p, a) => write!(f, "F{}_{}", p, a + 1),
            Symbol::Gravity => write!(f, "g0"),
        }
    }
}

/// A product of symbols with positive integer exponents, sorted by symbol.
#[derive(Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Debug, Default)]
pub struct Monomial(pub Vec<(Symbol, u32)>);

impl Monomial {
    /// The empty product, 1.
    pub fn one() -> Monomial {
        Monomial(Vec::new())
    }

    /// Exponent of `s` in this monomial (0 if absent).
    pub fn exponent(&self, s: Symbol) -> u32 {
        self.0.iter().find(|(x, _)| *x == s).map_or(0, |(_, e)| *e)
    }

    /// The product of two monomials.
    pub fn mul(&self, other: &Monomial) -> Monomial {
        let (a, b) = (&self.0, &other.0);
        let mut out = Vec::with_capacity(a.len() + b.len());
        let (mut i, mut j) = (0, 0);
        while i < a.len() && j < b.len() {
            match a[i].0.cmp(&b[j].0) {
                std::cmp::Ordering::Less => {
                    out.push(a[i]);
                    i += 1;
                }
                std::cmp::Ordering::Greater => {
                    out.push(b[j]);
                    j += 1;
                }
                std::cmp::Ordering::Equal => {
                    out.push((a[i].0, a[i].1 + b[j].1));
                    i += 1;
                    j += 1;
                }
            }
        }
        out.extend_from_slice(&a[i..]);
        out.extend_from_slice(&b[j..]);
        Monomial(out)
    }

    /// This monomial with the exponent of `s` lowered by one; `None` if `s` is absent.
    pub fn divide(&self, s: Symbol) -> Option<Monomial> {
        let k = self.0.iter().position(|(x, _)| *x == s)?;
        let mut out = self.0.clone();
        if out[k].1 == 1 {
            out.remove(k);
        } else {
            out[k].1 -= 1;
        }
        Some(Monomial(out))
    }

    /// Total degree.
    pub fn degree(&self) -> u32 {
        self.0.iter().map(|(_, e)| e).sum()
    }
}

/// A polynomial in canonical form: terms sorted by monomial, no zero coefficients, reduced
/// modulo sin^2 + cos^2 = 1 (no `Cos(i)` with exponent above 1).
#[derive(Clone, PartialEq, Eq, Hash, Default)]
pub struct Expr {
    terms: Vec<(Monomial, Coef)>,
}

impl Expr {
    /// The constant 0.
    pub fn zero() -> Expr {
        Expr { terms: Vec::new() }
    }

    /// A constant.
    pub fn constant(c: Coef) -> Expr {
        Expr::from_terms(vec![(Monomial::one(), c)])
    }

    /// An integer constant.
    pub fn int(n: i64) -> Expr {
        Expr::constant(Coef::int(n))
    }

    /// A symbol.
    pub fn symbol(s: Symbol) -> Expr {
        Expr { terms: vec![(Monomial(vec![(s, 1)]), Coef::one())] }
    }

    /// Builds the canonical form of an arbitrary list of terms (duplicates are merged,
    /// zeros dropped, the trigonometric identity applied).
    pub fn from_terms(terms: Vec<(Monomial, Coef)>) -> Expr {
        let mut reduced = Vec::with_capacity(terms.len());
        for (m, c) in terms {
            if !c.is_zero() {
                crate::simplify::reduce_term(m, c, &mut |m, c| reduced.push((m, c)));
            }
        }
        Expr::from_reduced_terms(reduced)
    }

    /// The canonical form of terms that are already reduced modulo the trigonometric
    /// identity (no `Cos` with an exponent above 1), in any order, possibly repeated.
    fn from_reduced_terms(mut terms: Vec<(Monomial, Coef)>) -> Expr {
        terms.sort_unstable_by(|a, b| a.0.cmp(&b.0));
        let mut out: Vec<(Monomial, Coef)> = Vec::with_capacity(terms.len());
        for (m, c) in terms {
            match out.last_mut() {
                Some((last, sum)) if *last == m => *sum = &*sum + &c,
                _ => out.push((m, c)),
            }
        }
        out.retain(|(_, c)| !c.is_zero());
        Expr { terms: out }
    }

    /// The sum of many expressions at once: one sort of all their terms instead of a merge per
    /// addition (which makes a sum of n terms cost n^2). The same canonical result as adding
    /// them one by one.
    pub fn sum<'e>(parts: impl IntoIterator<Item = &'e Expr>) -> Expr {
        Expr::from_reduced_terms(parts.into_iter().flat_map(|e| e.terms.iter().cloned()).collect())
    }

    /// The terms, sorted by monomial.
    pub fn terms(&self) -> &[(Monomial, Coef)] {
        &self.terms
    }

    /// True if this is the constant 0.
    pub fn is_zero(&self) -> bool {
        self.terms.is_empty()
    }

    /// The value if this is a constant.
    pub fn as_constant(&self) -> Option<Coef> {
        match self.terms.as_slice() {
            [] => Some(Coef::zero()),
            [(m, c)] if m.0.is_empty() => Some(c.clone()),
            _ => None,
        }
    }

    /// Sum.
    pub fn add(&self, other: &Expr) -> Expr {
        // Both sides are already reduced and their monomials are distinct, so a merge keeps
        // the normal form without a new reduction.
        let (a, b) = (&self.terms, &other.terms);
        let mut out = Vec::with_capacity(a.len() + b.len());
        let (mut i, mut j) = (0, 0);
        while i < a.len() && j < b.len() {
            match a[i].0.cmp(&b[j].0) {
                std::cmp::Ordering::Less => {
                    out.push(a[i].clone());
                    i += 1;
                }
                std::cmp::Ordering::Greater => {
                    out.push(b[j].clone());
                    j += 1;
                }
                std::cmp::Ordering::Equal => {
                    let c = &a[i].1 + &b[j].1;
                    if !c.is_zero() {
                        out.push((a[i].0.clone(), c));
                    }
                    i += 1;
                    j += 1;
                }
            }
        }
        out.extend_from_slice(&a[i..]);
        out.extend_from_slice(&b[j..]);
        Expr { terms: out }
    }

    /// Difference.
    pub fn sub(&self, other: &Expr) -> Expr {
        self.add(&other.neg())
    }

    /// Negation.
    pub fn neg(&self) -> Expr {
        Expr { terms: self.terms.iter().map(|(m, c)| (m.clone(), -c)).collect() }
    }

    /// Multiplication by an exact constant.
    pub fn scale(&self, k: &Coef) -> Expr {
        if k.is_zero() {
            return Expr::zero();
        }
        Expr { terms: self.terms.iter().map(|(m, c)| (m.clone(), c * k)).collect() }
    }

    /// Product.
    pub fn mul(&self, other: &Expr) -> Expr {
        let mut terms = Vec::with_capacity(self.terms.len() * other.terms.len());
        for (ma, ca) in &self.terms {
            for (mb, cb) in &other.terms {
                terms.push((ma.mul(mb), ca * cb));
            }
        }
        Expr::from_terms(terms)
    }

    /// Integer power, by repeated squaring.
    pub fn pow(&self, mut n: u32) -> Expr {
        if n == 1 {
            return self.clone();
        }
        let mut base = self.clone();
        let mut acc = Expr::int(1);
        while n > 0 {
            if n & 1 == 1 {
                acc = acc.mul(&base);
            }
            n >>= 1;
            if n > 0 {
                base = base.mul(&base);
            }
        }
        acc
    }

    /// All symbols that occur, sorted.
    pub fn symbols(&self) -> Vec<Symbol> {
        let mut s: Vec<Symbol> =
            self.terms.iter().flat_map(|(m, _)| m.0.iter().map(|(x, _)| *x)).collect();
        s.sort();
        s.dedup();
        s
    }

    /// True if any symbol satisfies `pred`.
    pub fn contains(&self, pred: impl Fn(Symbol) -> bool) -> bool {
        self.terms.iter().any(|(m, _)| m.0.iter().any(|(x, _)| pred(*x)))
    }

    /// Replaces every symbol for which `f` returns `Some` by that expression (`f` is asked
    /// once per symbol).
    pub fn substitute(&self, f: &impl Fn(Symbol) -> Option<Expr>) -> Expr {
        let replacements: Vec<(Symbol, Option<Expr>)> =
            self.symbols().into_iter().map(|s| (s, f(s))).collect();
        if replacements.iter().all(|(_, r)| r.is_none()) {
            return self.clone();
        }
        let replacement = |s: Symbol| -> Option<&Expr> {
            let k = replacements.binary_search_by(|(x, _)| x.cmp(&s)).ok()?;
            replacements[k].1.as_ref()
        };
        let mut powers: Vec<((Symbol, u32), Expr)> = Vec::new();
        let mut out: Vec<(Monomial, Coef)> = Vec::with_capacity(self.terms.len());
        'terms: for (m, c) in &self.terms {
            if !m.0.iter().any(|&(s, _)| replacement(s).is_some()) {
                out.push((m.clone(), c.clone()));
                continue;
            }
            let mut kept = Vec::with_capacity(m.0.len());
            let mut term: Option<Expr> = None;
            for &(s, e) in &m.0 {
                let Some(v) = replacement(s) else {
                    kept.push((s, e));
                    continue;
                };
                if v.is_zero() {
                    continue 'terms;
                }
                let power = match powers.iter().find(|(k, _)| *k == (s, e)) {
                    Some((_, p)) => p,
                    None => {
                        powers.push(((s, e), v.pow(e)));
                        &powers.last().expect("just pushed").1
                    }
                };
                term = Some(match term {
                    None => power.clone(),
                    Some(t) => t.mul(power),
                });
            }
            let kept = Monomial(kept);
            for (tm, tc) in term.expect("a factor was replaced").terms() {
                out.push((tm.mul(&kept), tc * c));
            }
        }
        Expr::from_terms(out)
    }

    /// Numeric value, with `value(s)` giving each symbol's value.
    pub fn eval(&self, value: &impl Fn(Symbol) -> f64) -> f64 {
        self.terms
            .iter()
            .map(|(m, c)| m.0.iter().fold(c.to_f64(), |acc, &(s, e)| acc * value(s).powi(e as i32)))
            .sum()
    }

    /// Number of terms.
    pub fn len(&self) -> usize {
        self.terms.len()
    }

    /// True if there are no terms (the expression is 0).
    pub fn is_empty(&self) -> bool {
        self.terms.is_empty()
    }
}

impl fmt::Debug for Expr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}

impl fmt::Display for Expr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.terms.is_empty() {
            return write!(f, "0");
        }
        for (k, (m, c)) in self.terms.iter().enumerate() {
            let (sign, mag) = if c.is_negative() { ("-", c.abs()) } else { ("+", c.clone()) };
            if k > 0 || sign == "-" {
                write!(f, "{}{}", if k > 0 { " " } else { "" }, sign)?;
                if k > 0 {
                    write!(f, " ")?;
                }
            }
            let mut parts: Vec<String> = Vec::new();
            if !mag.is_one() || m.0.is_empty() {
                parts.push(mag.to_string());
            }
            for (s, e) in &m.0 {
                parts.push(if *e == 1 { s.to_string() } else { format!("{s}^{e}") });
            }
            write!(f, "{}", parts.join("*"))?;
        }
        Ok(())
    }
}

/// Named intermediate quantities of a derivation.
#[derive(Clone, Debug, Default)]
pub struct Context {
    definitions: Vec<(String, Expr)>,
}

impl Context {
    /// An empty context.
    pub fn new() -> Context {
        Context::default()
    }

    /// Names `value`; returns the new symbol as an expression. A constant or a single symbol
    /// is returned as it is, since naming it would save nothing.
    pub fn define(&mut self, name: impl Into<String>, value: Expr) -> Expr {
        let trivial = value.as_constant().is_some()
            || (value.terms.len() == 1
                && value.terms[0].1.is_one()
                && value.terms[0].0 .0.len() == 1
                && value.terms[0].0 .0[0].1 == 1);
        if trivial {
            return value;
        }
        let id = self.definitions.len() as u32;
        self.definitions.push((name.into(), value));
        Expr::symbol(Symbol::Aux(id))
    }

    /// Definition of an auxiliary symbol.
    pub fn definition(&self, id: u32) -> &Expr {
        &self.definitions[id as usize].1
    }

    /// Name given to an auxiliary symbol.
    pub fn name(&self, id: u32) -> &str {
        &self.definitions[id as usize].0
    }

    /// All definitions, in order (each refers only to earlier ones).
    pub fn definitions(&self) -> &[(String, Expr)] {
        &self.definitions
    }

    /// Replaces every definition by `f(definition)` (for a substitution applied to the
    /// whole derivation, such as the small-angle approximation).
    pub fn map_definitions(&mut self, f: impl Fn(&Expr) -> Expr) {
        for d in &mut self.definitions {
            d.1 = f(&d.1);
        }
    }

    /// Substitutes all auxiliary symbols recursively: the fully expanded canonical form.
    /// (To expand many expressions, an [`Expander`] shares the expanded definitions.)
    pub fn expand(&self, e: &Expr) -> Expr {
        Expander::new(self).expand(e)
    }

    /// Numeric value of an expression that may contain auxiliary symbols.
    pub fn eval(&self, e: &Expr, value: &impl Fn(Symbol) -> f64) -> f64 {
        let mut aux = Vec::with_capacity(self.definitions.len());
        for (_, d) in &self.definitions {
            let v = d.eval(&|s| match s {
                Symbol::Aux(n) => aux_value(&aux, n),
                other => value(other),
            });
            aux.push(v);
        }
        e.eval(&|s| match s {
            Symbol::Aux(n) => aux_value(&aux, n),
            other => value(other),
        })
    }
}

fn aux_value(values: &[f64], n: u32) -> f64 {
    values[n as usize]
}

/// Expansion of many expressions in one context, with each definition expanded once.
#[derive(Debug)]
pub struct Expander<'a> {
    context: &'a Context,
    cache: Vec<Option<Expr>>,
}

impl<'a> Expander<'a> {
    /// An expander for `context` (whose definitions must not change while it is used).
    pub fn new(context: &'a Context) -> Expander<'a> {
        Expander { context, cache: vec![None; context.definitions.len()] }
    }

    /// The fully expanded canonical form of `e` (see [`Context::expand`]).
    pub fn expand(&mut self, e: &Expr) -> Expr {
        if !e.contains(|s| matches!(s, Symbol::Aux(_))) {
            return e.clone();
        }
        for s in e.symbols() {
            if let Symbol::Aux(n) = s {
                self.definition(n);
            }
        }
        let cache = &self.cache;
        e.substitute(&|s| match s {
            Symbol::Aux(n) => cache[n as usize].clone(),
            _ => None,
        })
    }

    fn definition(&mut self, n: u32) {
        if self.cache[n as usize].is_none() {
            let x = self.expand(&self.context.definitions[n as usize].1);
            self.cache[n as usize] = Some(x);
        }
    }
}
