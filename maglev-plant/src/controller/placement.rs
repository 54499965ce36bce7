//! Eigenvalue assignment for single-input systems (Ackermann's formula) and an eigenvalue
//! solver with diagonal balancing.
//!
//! Both work on any order n. The caller is expected to hand in a reasonably scaled system
//! (see [`super::design()`], which scales states, input and time before calling [`ackermann`]);
//! [`eigenvalues`] balances its matrix itself.

use nalgebra::linalg::balancing::balance_parlett_reinsch;
use nalgebra::linalg::{Schur, SVD};
use nalgebra::{Complex, DMatrix, DVector};

/// Iterations the SVD and the Schur decomposition may take before they count as failed
/// (nalgebra's own default is no limit; for a 4 x 4 matrix they need a few dozen).
const MAX_ITERATIONS: usize = 10_000;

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
    /// A matrix has entries that are not finite numbers (a parameter far out of its range
    /// gives an infinite or undefined derivative): nothing can be computed from it.
    NotFinite(String),
    /// The eigenvalue or singular value iteration did not converge.
    NoConvergence(String),
}

impl std::fmt::Display for PlacementError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PlacementError::InvalidPoles(why) => write!(f, "invalid closed-loop poles: {why}"),
            PlacementError::Uncontrollable { reciprocal_condition } => write!(
                f,
                "the linearised plant is not controllable (controllability matrix reciprocal \
                 condition {reciprocal_condition:e})"
            ),
            PlacementError::NotFinite(what) => write!(
                f,
                "{what} has entries that are not finite numbers (a parameter is far out of its \
                 range)"
            ),
            PlacementError::NoConvergence(what) => write!(f, "{what} did not converge"),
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
/// found by solving C^T q = e_n (LU with partial pivoting). Fails if C is numerically singular.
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
    if !(a.iter().all(|x| x.is_finite()) && b.iter().all(|x| x.is_finite())) {
        return Err(PlacementError::NotFinite("the plant (A, b)".into()));
    }
    // Controllability matrix.
    let mut c = DMatrix::<f64>::zeros(n, n);
    let mut col = b.clone();
    for j in 0..n {
        c.set_column(j, &col);
        col = a * &col;
    }
    if !c.iter().all(|x| x.is_finite()) {
        return Err(PlacementError::NotFinite("the controllability matrix".into()));
    }
    let sv = SVD::try_new(c.clone(), false, false, f64::EPSILON, MAX_ITERATIONS)
        .ok_or_else(|| {
            PlacementError::NoConvergence("the SVD of the controllability matrix".into())
        })?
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

/// Eigenvalues of a real square matrix (scaled by a power of two to entries of at most one,
/// balanced, then the real Schur form), sorted by [`sort_poles`].
///
/// A matrix with an entry that is not finite is refused (balancing would never end), and so is
/// one whose Schur iteration does not converge.
pub fn eigenvalues(a: &DMatrix<f64>) -> Result<Vec<Complex<f64>>, PlacementError> {
    if !a.iter().all(|x| x.is_finite()) {
        return Err(PlacementError::NotFinite("the matrix".into()));
    }
    // Row and column norms of entries near the largest double overflow, and balancing then
    // loops for ever; the power of two keeps the eigenvalues' mantissas.
    let largest = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let scale = if largest > 0.0 { 2f64.powi(largest.log2().ceil() as i32) } else { 1.0 };
    let balanced = balance(&a.map(|x| x / scale));
    let schur = Schur::try_new(balanced, f64::EPSILON, MAX_ITERATIONS)
        .ok_or_else(|| PlacementError::NoConvergence("the eigenvalue iteration".into()))?;
    let mut ev: Vec<Complex<f64>> = schur.complex_eigenvalues().iter().map(|z| z * scale).collect();
    sort_poles(&mut ev);
    Ok(ev)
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
        let ev = eigenvalues(&cl).unwrap();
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
        let ev = eigenvalues(&a).unwrap();
        assert_eq!(ev.len(), 4);
        for y in [c(-1.0, -2.0), c(-1.0, 0.0), c(-1.0, 2.0), c(-2.0, 0.0)] {
            assert!(ev.iter().any(|x| (x - y).norm() < 1e-9 * y.norm()), "{y} not in {ev:?}");
        }
    }

    #[test]
    fn uncontrollable_pair_is_reported() {
        let a = DMatrix::from_row_slice(2, 2, &[-1.0, 0.0, 0.0, -2.0]);
        let b = DVector::from_vec(vec![1.0, 0.0]);
        let err = ackermann(&a, &b, &[c(-3.0, 0.0), c(-4.0, 0.0)]).unwrap_err();
        assert!(matches!(err, PlacementError::Uncontrollable { .. }));
    }

    /// Balancing and the SVD and Schur iterations loop for ever on a matrix with an infinite
    /// or NaN entry, and balancing also on one whose row norms overflow; those are refused or
    /// scaled, never a hang.
    #[test]
    fn matrices_that_are_not_finite_or_near_overflow_end_in_an_error_or_a_result() {
        let b = DVector::from_vec(vec![0.0, 1.0]);
        for bad in [f64::INFINITY, f64::NAN] {
            let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, bad, 0.0]);
            assert!(matches!(eigenvalues(&a), Err(PlacementError::NotFinite(_))));
            let err = ackermann(&a, &b, &[c(-1.0, 0.0), c(-2.0, 0.0)]).unwrap_err();
            assert!(matches!(err, PlacementError::NotFinite(_)), "{err}");
            assert!(!err.to_string().contains("NaN"), "{err}");
        }
        // Entries near the largest double: eigenvalues +-1e300 i.
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1e300, -1e300, 0.0]);
        let ev = eigenvalues(&a).unwrap();
        assert!((ev[0].im + 1e300).abs() < 1e285 && (ev[1].im - 1e300).abs() < 1e285, "{ev:?}");
        // A controllability matrix that overflows: [b, A b] with A b infinite.
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1e300, 0.0, 1e300]);
        let b = DVector::from_vec(vec![0.0, 1e10]);
        let err = ackermann(&a, &b, &[c(-1.0, 0.0), c(-2.0, 0.0)]).unwrap_err();
        assert!(matches!(err, PlacementError::NotFinite(_)), "{err}");
    }
}
