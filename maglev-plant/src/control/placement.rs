//! Eigenvalue assignment for single-input systems (Ackermann's formula) and an eigenvalue
//! solver with diagonal balancing.
//!
//! Both work on any order n. The caller is expected to hand in a reasonably scaled system
//! (see [`super::design()`], which scales states, input and time before calling [`ackermann`]);
//! [`eigenvalues`] balances its matrix itself.

use nalgebra::linalg::balancing::balance_parlett_reinsch;
use nalgebra::{Complex, DMatrix, DVector};

/// Why a set of poles could not be assigned.
#[derive(Debug, Clone, PartialEq)]
pub enum PlacementError {
    /// The requested poles are not a valid set: wrong number, not finite, or a complex pole
    /// without its conjugate.
    InvalidPoles(String),
    /// The pair (A, b) is not controllable (numerically): the controllability matrix is
    /// singular to working precision.
    Uncontrollable {
        /// Reciprocal condition number (smallest over largest singular value) found.
        reciprocal_condition: f64,
    },
}

impl std::fmt::Display for PlacementError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PlacementError::InvalidPoles(why) => write!(f, "invalid closed-loop poles: {why}"),
            PlacementError::Uncontrollable { reciprocal_condition }
                if reciprocal_condition.is_nan() =>
            {
                write!(
                    f,
                    "the linearised plant is not controllable: its matrices are not finite \
                     numbers (a magnet or mass far out of range?)"
                )
            }
            PlacementError::Uncontrollable { reciprocal_condition } => write!(
                f,
                "the linearised plant is not controllable (controllability matrix reciprocal \
                 condition {reciprocal_condition:e})"
            ),
        }
    }
}

impl std::error::Error for PlacementError {}

/// Relative tolerance used to pair complex poles with their conjugates.
const CONJUGATE_TOLERANCE: f64 = 1e-9;

/// Coefficients of the monic polynomial prod (s - p_i) with real coefficients, lowest order
/// first: `[c_0, c_1, ..., c_{n-1}]` for s^n + c_{n-1} s^{n-1} + ... + c_0.
///
/// Complex poles must come in conjugate pairs (relative tolerance 1e-9); each pair is
/// multiplied as the exact real quadratic s^2 - 2 Re(p) s + |p|^2.
pub fn characteristic_polynomial(poles: &[Complex<f64>]) -> Result<Vec<f64>, PlacementError> {
    if let Some(p) = poles.iter().find(|p| !(p.re.is_finite() && p.im.is_finite())) {
        return Err(PlacementError::InvalidPoles(format!("pole {p} is not finite")));
    }
    let mut used = vec![false; poles.len()];
    // Polynomial coefficients, lowest order first, starting from the constant 1.
    let mut poly = vec![1.0];
    let mul = |poly: &mut Vec<f64>, factor: &[f64]| {
        let mut out = vec![0.0; poly.len() + factor.len() - 1];
        for (i, a) in poly.iter().enumerate() {
            for (j, b) in factor.iter().enumerate() {
                out[i + j] += a * b;
            }
        }
        *poly = out;
    };
    for i in 0..poles.len() {
        if used[i] {
            continue;
        }
        used[i] = true;
        let p = poles[i];
        let scale = p.norm().max(f64::MIN_POSITIVE);
        if p.im.abs() <= CONJUGATE_TOLERANCE * scale {
            mul(&mut poly, &[-p.re, 1.0]);
            continue;
        }
        let partner = (0..poles.len())
            .filter(|&j| !used[j])
            .find(|&j| (poles[j] - p.conj()).norm() <= CONJUGATE_TOLERANCE * scale);
        match partner {
            Some(j) => {
                used[j] = true;
                // Average the pair so that the quadratic is exactly real.
                let re = 0.5 * (p.re + poles[j].re);
                let im = 0.5 * (p.im.abs() + poles[j].im.abs());
                mul(&mut poly, &[re * re + im * im, -2.0 * re, 1.0]);
            }
            None => {
                return Err(PlacementError::InvalidPoles(format!(
                    "complex pole {} has no conjugate partner {} in the list",
                    fmt_complex(p),
                    fmt_complex(p.conj())
                )))
            }
        }
    }
    // Drop the leading 1.
    poly.pop();
    Ok(poly)
}

fn fmt_complex(p: Complex<f64>) -> String {
    if p.im >= 0.0 {
        format!("{}+{}i", p.re, p.im)
    } else {
        format!("{}-{}i", p.re, -p.im)
    }
}

/// Ackermann's formula: the gain row k such that A - b k has the eigenvalues `poles`
/// (state feedback u = -k x).
///
/// k = e_n^T C^{-1} p(A), with the controllability matrix C = \[b, A b, ..., A^{n-1} b\] and the
/// desired characteristic polynomial p. Instead of inverting C, the row q^T = e_n^T C^{-1} is
/// found by solving C^T q = e_n (LU with partial pivoting). Fails if C is numerically singular
/// or not finite, or if the characteristic polynomial overflows; every step is bounded (the
/// singular values of C by an iteration limit).
pub fn ackermann(
    a: &DMatrix<f64>,
    b: &DVector<f64>,
    poles: &[Complex<f64>],
) -> Result<DVector<f64>, PlacementError> {
    let n = a.nrows();
    assert!(a.is_square() && b.len() == n, "ackermann: A must be n x n and b of length n");
    if poles.len() != n {
        return Err(PlacementError::InvalidPoles(format!(
            "{} poles given for a system of order {n}",
            poles.len()
        )));
    }
    let coeffs = characteristic_polynomial(poles)?;
    if coeffs.iter().any(|c| !c.is_finite()) {
        return Err(PlacementError::InvalidPoles(
            "the characteristic polynomial of these poles overflows".into(),
        ));
    }
    if a.iter().chain(b.iter()).any(|x| !x.is_finite()) {
        return Err(PlacementError::Uncontrollable { reciprocal_condition: f64::NAN });
    }
    // Controllability matrix.
    let mut c = DMatrix::<f64>::zeros(n, n);
    let mut col = b.clone();
    for j in 0..n {
        c.set_column(j, &col);
        col = a * &col;
    }
    if c.iter().any(|x| !x.is_finite()) {
        return Err(PlacementError::Uncontrollable { reciprocal_condition: f64::NAN });
    }
    // nalgebra's `svd` iterates without a limit; this one has one.
    let sv = nalgebra::SVD::try_new(c.clone(), false, false, f64::EPSILON, 100 * n.max(1))
        .ok_or(PlacementError::Uncontrollable { reciprocal_condition: f64::NAN })?
        .singular_values;
    let smax = sv.max();
    let smin = sv.min();
    let rcond = if smax > 0.0 { smin / smax } else { 0.0 };
    if rcond.is_nan() || rcond <= 1e-13 {
        return Err(PlacementError::Uncontrollable { reciprocal_condition: rcond });
    }
    // p(A) by Horner's scheme: (((A + c_{n-1}) A + c_{n-2}) A + ...) + c_0.
    let id = DMatrix::<f64>::identity(n, n);
    let mut p = a.clone() + &id * coeffs[n - 1];
    for k in (0..n - 1).rev() {
        p = &p * a + &id * coeffs[k];
    }
    let mut e_n = DVector::<f64>::zeros(n);
    e_n[n - 1] = 1.0;
    let q = c
        .transpose()
        .lu()
        .solve(&e_n)
        .ok_or(PlacementError::Uncontrollable { reciprocal_condition: rcond })?;
    Ok(p.transpose() * q)
}

/// Diagonal balancing by nalgebra's `balance_parlett_reinsch` (Parlett and Reinsch with
/// 2-norms, the scaling step of LAPACK's `dgebal` without permutations): returns D^{-1} A D
/// with D a diagonal of powers of two chosen so that each row and its column have comparable
/// norms. The eigenvalues are unchanged (powers of two scale without rounding), but a badly
/// scaled matrix (states in m, m/s and A together) is made fit for the QR algorithm.
pub fn balance(a: &DMatrix<f64>) -> DMatrix<f64> {
    let mut m = a.clone();
    balance_parlett_reinsch(&mut m);
    m
}

/// Eigenvalues of a real square matrix (balanced, then the real Schur form), sorted by
/// [`sort_poles`]; all NaN where [`try_eigenvalues`] finds none (a matrix with an entry that
/// is not finite, or no convergence).
pub fn eigenvalues(a: &DMatrix<f64>) -> Vec<Complex<f64>> {
    try_eigenvalues(a).unwrap_or_else(|| vec![Complex::new(f64::NAN, f64::NAN); a.nrows()])
}

/// Most iterations of the QR algorithm per row of the matrix (LAPACK allows 30).
const QR_ITERATIONS_PER_ROW: usize = 100;

/// Eigenvalues of a real square matrix, sorted by [`sort_poles`], or `None` if an entry is not
/// finite or the QR algorithm does not converge within 100 iterations per row.
///
/// Every step is bounded: a matrix whose largest entry is beyond 1e100 (or below 1e-100) is
/// first scaled so that it is 1e100 (1e-100), so that the norms the balancing computes cannot
/// overflow (the eigenvalues are scaled back); then it is balanced (Parlett-Reinsch, powers of
/// two) and reduced to the real Schur form by nalgebra's `Schur::try_new` with an iteration
/// limit (nalgebra's `complex_eigenvalues` iterates without one, and its balancing loops
/// forever on an infinite entry).
pub fn try_eigenvalues(a: &DMatrix<f64>) -> Option<Vec<Complex<f64>>> {
    let n = a.nrows();
    if !a.is_square() || a.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let amax = a.amax();
    if amax == 0.0 {
        return Some(vec![Complex::new(0.0, 0.0); n]);
    }
    // Only a matrix whose squares would overflow or underflow is rescaled, and only as far as
    // needed (dividing also shifts its smallest entries toward underflow).
    let scale = if amax > 1e100 {
        amax / 1e100
    } else if amax < 1e-100 {
        amax / 1e-100
    } else {
        1.0
    };
    let m = balance(&(a / scale));
    let schur = nalgebra::Schur::try_new(m, f64::EPSILON, QR_ITERATIONS_PER_ROW * n.max(1))?;
    let mut ev: Vec<Complex<f64>> = schur.complex_eigenvalues().iter().map(|z| z * scale).collect();
    if ev.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
        return None;
    }
    sort_poles(&mut ev);
    Some(ev)
}

/// Sorts poles by decreasing real part (the slowest stable pole first), then by increasing
/// imaginary part, and makes the imaginary part of numerically real poles exactly zero.
pub fn sort_poles(poles: &mut [Complex<f64>]) {
    for p in poles.iter_mut() {
        if p.im.abs() <= 1e-12 * p.norm() {
            p.im = 0.0;
        }
    }
    poles.sort_by(|x, y| y.re.total_cmp(&x.re).then(x.im.total_cmp(&y.im)));
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(re: f64, im: f64) -> Complex<f64> {
        Complex::new(re, im)
    }

    #[test]
    fn polynomial_of_real_and_complex_poles() {
        // (s + 1)(s^2 + 2 s + 5) = s^3 + 3 s^2 + 7 s + 5
        let p = characteristic_polynomial(&[c(-1.0, 2.0), c(-1.0, 0.0), c(-1.0, -2.0)]).unwrap();
        assert_eq!(p, vec![5.0, 7.0, 3.0]);
        assert!(characteristic_polynomial(&[c(-1.0, 2.0), c(-1.0, 0.0)]).is_err());
    }

    #[test]
    fn ackermann_places_poles_of_a_badly_scaled_chain() {
        // Triple integrator with very different state scales.
        let a = DMatrix::from_row_slice(3, 3, &[0.0, 1e3, 0.0, 0.0, 0.0, 1e-4, 0.0, 0.0, -5.0]);
        let b = DVector::from_vec(vec![0.0, 0.0, 2.0]);
        let poles = [c(-3.0, 4.0), c(-3.0, -4.0), c(-10.0, 0.0)];
        let k = ackermann(&a, &b, &poles).unwrap();
        let cl = &a - &b * k.transpose();
        let ev = eigenvalues(&cl);
        let mut want = poles.to_vec();
        sort_poles(&mut want);
        for (x, y) in ev.iter().zip(&want) {
            assert!((x - y).norm() < 1e-9 * y.norm(), "{x} vs {y}");
        }
    }

    #[test]
    fn balancing_evens_out_a_badly_scaled_matrix_and_keeps_its_eigenvalues() {
        // A0 = companion matrix of (s + 1)(s + 2)(s^2 + 2 s + 5), then D A0 D^-1 with D =
        // diag(2^30, 2^10, 2^-10, 2^-30): the same eigenvalues, entries 2^20 and 10 2^-60 apart.
        let a0 = DMatrix::from_row_slice(
            4,
            4,
            &[
                0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, -10.0, -19.0, -13.0,
                -5.0,
            ],
        );
        let d = [2f64.powi(30), 2f64.powi(10), 2f64.powi(-10), 2f64.powi(-30)];
        let a = DMatrix::from_fn(4, 4, |i, j| d[i] * a0[(i, j)] / d[j]);
        let b = balance(&a);
        // Every entry of B is an entry of A times a power of two: B = E^-1 A E with E diagonal.
        let ratio = |m: &DMatrix<f64>| {
            let nonzero = m.iter().filter(|x| **x != 0.0).map(|x| x.abs());
            let (lo, hi) = nonzero.fold((f64::INFINITY, 0.0f64), |(l, h), x| (l.min(x), h.max(x)));
            hi / lo
        };
        assert!(ratio(&a) > 1e20, "{}", ratio(&a));
        assert!(ratio(&b) < 1e3, "balanced spread {}", ratio(&b));
        for i in 0..4 {
            assert_eq!(b[(i, i)], a[(i, i)]);
            let (row, col) = (b.row(i).norm(), b.column(i).norm());
            assert!(row / col < 4.0 && col / row < 4.0, "row {i}: {row} vs column {col}");
            for j in 0..4 {
                // Products of powers of two and the entry: the mantissa is kept.
                let (x, y) = (a[(i, j)], b[(i, j)]);
                assert_eq!(x == 0.0, y == 0.0);
                if x != 0.0 {
                    assert_eq!((y / x).log2().fract(), 0.0, "({i}, {j}): {x} -> {y}");
                }
            }
        }
        // Three poles share the real part -1, so their order depends on rounding: match each.
        let ev = eigenvalues(&a);
        assert_eq!(ev.len(), 4);
        for y in [c(-1.0, -2.0), c(-1.0, 0.0), c(-1.0, 2.0), c(-2.0, 0.0)] {
            assert!(ev.iter().any(|x| (x - y).norm() < 1e-9 * y.norm()), "{y} not in {ev:?}");
        }
    }

    #[test]
    fn matrices_that_would_make_nalgebra_loop_forever_are_refused() {
        // An infinite entry keeps nalgebra's balancing halving an infinite norm forever, a NaN
        // keeps its QR iteration (which has no limit) from converging.
        for bad in [f64::INFINITY, f64::NAN] {
            let a = DMatrix::from_row_slice(2, 2, &[1.0, bad, 0.0, 2.0]);
            assert_eq!(try_eigenvalues(&a), None);
            assert!(eigenvalues(&a).iter().all(|z| z.re.is_nan()));
            let b = DVector::from_vec(vec![0.0, 1.0]);
            assert!(ackermann(&a, &b, &[c(-1.0, 0.0), c(-2.0, 0.0)]).is_err());
        }
        // Huge but finite entries (their squares overflow) and tiny ones are fine.
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1e200, -1e-200, 0.0]);
        let ev = try_eigenvalues(&a).unwrap();
        assert!(ev.iter().all(|z| (z.norm() - 1.0).abs() < 1e-12), "{ev:?}");
        let zero = DMatrix::<f64>::zeros(3, 3);
        assert_eq!(try_eigenvalues(&zero).unwrap(), vec![c(0.0, 0.0); 3]);
        // Poles whose polynomial overflows.
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = DVector::from_vec(vec![0.0, 1.0]);
        let e = ackermann(&a, &b, &[c(-1e200, 0.0), c(-1e200, 0.0)]).unwrap_err();
        assert!(e.to_string().contains("overflows"), "{e}");
    }

    #[test]
    fn uncontrollable_pair_is_reported() {
        let a = DMatrix::from_row_slice(2, 2, &[-1.0, 0.0, 0.0, -2.0]);
        let b = DVector::from_vec(vec![1.0, 0.0]);
        let err = ackermann(&a, &b, &[c(-3.0, 0.0), c(-4.0, 0.0)]).unwrap_err();
        assert!(matches!(err, PlacementError::Uncontrollable { .. }));
    }
}
