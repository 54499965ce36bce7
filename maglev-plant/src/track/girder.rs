//! A girder continuous over its piers: one Euler-Bernoulli beam over several spans, pinned at
//! every pier (no deflection there, free to turn), its modes from a finite-element model.
//!
//! Each span is cut into equal elements with cubic Hermite shape functions (deflection and slope
//! at the nodes; the consistent mass and stiffness matrices of Przemieniecki's beam element).
//! The modes solve K phi = omega^2 M phi with the piers' deflections held at zero; they are
//! normalised to unit modal mass (phi^T M phi = 1) and kept from the lowest up, as many as the
//! spans have modes each. With eight elements for every mode of a span the kept frequencies
//! are within 3e-5 of the exact ones, the lowest within 1e-7 (tested), and a mode shape is read anywhere by
//! the element's Hermite interpolation of its nodes, with the slope continuous over the piers.

use nalgebra::{DMatrix, SymmetricEigen};

/// The most degrees of freedom of a girder's element model (its eigenproblem is dense).
pub const MAX_GIRDER_DOFS: usize = 1200;

/// One girder's modes (module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct Girder {
    /// The elements' starts from the girder's start \[m\], then the girder's end.
    element_starts: Vec<f64>,
    /// The first element of each span, then the element count.
    span_elements: Vec<usize>,
    /// omega of each kept mode \[rad/s\], increasing.
    frequencies: Vec<f64>,
    /// Per node, per kept mode: the deflection \[m per unit modal coordinate\] then the slope
    /// \[1/m\]: `nodal[(node * modes + mode) * 2 + {0, 1}]`.
    nodal: Vec<f64>,
}

/// Where a point of a girder is: an element, the fraction of it, and its length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GirderPoint {
    /// The element's index.
    pub element: usize,
    /// The fraction t of the element's length from its start, in \[0, 1\].
    pub fraction: f64,
    /// The element's length \[m\].
    pub length: f64,
}

impl Girder {
    /// The girder over spans of `lengths` \[m\] of a beam of `mass_per_length` \[kg/m\] and
    /// bending stiffness `bending_stiffness` \[N m^2\], keeping `modes_per_span` modes for each
    /// span. The caller checks that the numbers are positive and finite. `Err` names why the
    /// model is too large.
    pub fn new(
        lengths: &[f64],
        mass_per_length: f64,
        bending_stiffness: f64,
        modes_per_span: usize,
    ) -> Result<Girder, String> {
        let per_span = elements_per_span(modes_per_span);
        let elements = per_span * lengths.len();
        let nodes = elements + 1;
        let dofs = Girder::degrees_of_freedom(lengths.len(), modes_per_span);
        if dofs > MAX_GIRDER_DOFS {
            return Err(format!(
                "{} spans of {modes_per_span} modes each make a girder model of {dofs} degrees of \
                 freedom, more than {MAX_GIRDER_DOFS}: fewer spans per girder or fewer modes",
                lengths.len()
            ));
        }
        let mut element_starts = Vec::with_capacity(elements + 1);
        let mut span_elements = Vec::with_capacity(lengths.len() + 1);
        let mut at = 0.0;
        for &length in lengths {
            span_elements.push(element_starts.len());
            let h = length / per_span as f64;
            for e in 0..per_span {
                element_starts.push(at + e as f64 * h);
            }
            at += length;
        }
        element_starts.push(at);
        span_elements.push(elements);
        // The free degrees of freedom: node i's deflection (2 i) unless it is a pier, its slope
        // (2 i + 1) always.
        let pier = |node: usize| span_elements.binary_search(&node).is_ok();
        let mut free = vec![usize::MAX; 2 * nodes];
        let mut count = 0;
        for (dof, index) in free.iter_mut().enumerate() {
            if dof % 2 == 1 || !pier(dof / 2) {
                *index = count;
                count += 1;
            }
        }
        let (mut mass, mut stiffness) =
            (DMatrix::zeros(count, count), DMatrix::zeros(count, count));
        for e in 0..elements {
            let h = element_starts[e + 1] - element_starts[e];
            let (m, k) = element_matrices(h, mass_per_length, bending_stiffness);
            let global = [2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3].map(|d| free[d]);
            for a in 0..4 {
                for b in 0..4 {
                    if global[a] != usize::MAX && global[b] != usize::MAX {
                        mass[(global[a], global[b])] += m[a][b];
                        stiffness[(global[a], global[b])] += k[a][b];
                    }
                }
            }
        }
        // K phi = omega^2 M phi as a symmetric problem: M = L L^T, (L^-1 K L^-T) v = omega^2 v,
        // phi = L^-T v, which has unit modal mass.
        let lower = mass.cholesky().ok_or("the girder's mass matrix is not positive")?.unpack();
        let left = lower.solve_lower_triangular(&stiffness).ok_or("singular mass matrix")?;
        let reduced = lower.solve_lower_triangular(&left.transpose()).ok_or("singular mass")?;
        let reduced = (&reduced + reduced.transpose()) * 0.5;
        let eigen = SymmetricEigen::new(reduced);
        let mut order: Vec<usize> = (0..count).collect();
        order.sort_by(|&a, &b| eigen.eigenvalues[a].total_cmp(&eigen.eigenvalues[b]));
        let kept = (modes_per_span * lengths.len()).min(count);
        let upper = lower.transpose();
        let mut frequencies = Vec::with_capacity(kept);
        let mut nodal = vec![0.0; nodes * kept * 2];
        for (j, &index) in order.iter().take(kept).enumerate() {
            let v = eigen.eigenvectors.column(index).into_owned();
            let mut phi = upper.solve_upper_triangular(&v).ok_or("singular mass")?;
            // The first of the largest deflections positive, so that the modes do not depend on
            // the solver's choice of sign (an antisymmetric mode has two largest, equal but for
            // rounding: the first node within 1e-6 of the largest decides).
            let deflections = (0..2 * nodes).filter(|d| d % 2 == 0 && free[*d] != usize::MAX);
            let largest = deflections.clone().map(|d| phi[free[d]].abs()).fold(0.0, f64::max);
            let first =
                deflections.map(|d| phi[free[d]]).find(|p| p.abs() >= (1.0 - 1e-6) * largest);
            if first.is_some_and(|p| p < 0.0) {
                phi.neg_mut();
            }
            frequencies.push(eigen.eigenvalues[index].max(0.0).sqrt());
            for (dof, &index) in free.iter().enumerate() {
                if index != usize::MAX {
                    nodal[((dof / 2) * kept + j) * 2 + dof % 2] = phi[index];
                }
            }
        }
        Ok(Girder { element_starts, span_elements, frequencies, nodal })
    }

    /// The size of the element model of a girder over `spans` spans of `modes_per_span` modes
    /// each: deflection and slope at every node, less the deflection at every pier.
    pub fn degrees_of_freedom(spans: usize, modes_per_span: usize) -> usize {
        let nodes = elements_per_span(modes_per_span) * spans + 1;
        2 * nodes - (spans + 1)
    }

    /// The kept modes' circular frequencies omega \[rad/s\], increasing.
    pub fn frequencies(&self) -> &[f64] {
        &self.frequencies
    }

    /// Number of kept modes.
    pub fn modes(&self) -> usize {
        self.frequencies.len()
    }

    /// The girder's length \[m\].
    pub fn length(&self) -> f64 {
        self.element_starts.last().copied().unwrap_or(0.0)
    }

    /// Where the point `x` \[m\] from the girder's start is (clamped to the girder).
    #[inline]
    pub fn locate(&self, x: f64) -> GirderPoint {
        let elements = self.element_starts.len() - 1;
        let e = self.element_starts.partition_point(|&a| a <= x).clamp(1, elements) - 1;
        let (start, end) = (self.element_starts[e], self.element_starts[e + 1]);
        let length = end - start;
        GirderPoint { element: e, fraction: ((x - start) / length).clamp(0.0, 1.0), length }
    }

    /// The point at the fraction `fraction` of span `span`'s length.
    pub fn span_point(&self, span: usize, fraction: f64) -> GirderPoint {
        let (first, last) = (self.span_elements[span], self.span_elements[span + 1]);
        let (start, end) = (self.element_starts[first], self.element_starts[last]);
        self.locate(start + fraction.clamp(0.0, 1.0) * (end - start))
    }

    /// Calls `each(j, phi_j, dphi_j/dx)` for every kept mode j at `at` (shape \[-\] per unit
    /// modal coordinate, slope \[1/m\]).
    #[inline]
    pub fn for_each_shape(&self, at: &GirderPoint, mut each: impl FnMut(usize, f64, f64)) {
        let (t, h) = (at.fraction, at.length);
        let (t2, t3) = (t * t, t * t * t);
        let shape = [
            1.0 - 3.0 * t2 + 2.0 * t3,
            h * (t - 2.0 * t2 + t3),
            3.0 * t2 - 2.0 * t3,
            h * (t3 - t2),
        ];
        let slope = [
            (-6.0 * t + 6.0 * t2) / h,
            1.0 - 4.0 * t + 3.0 * t2,
            (6.0 * t - 6.0 * t2) / h,
            3.0 * t2 - 2.0 * t,
        ];
        let modes = self.modes();
        let start = &self.nodal[at.element * modes * 2..][..modes * 2];
        let end = &self.nodal[(at.element + 1) * modes * 2..][..modes * 2];
        for j in 0..modes {
            let values = [start[2 * j], start[2 * j + 1], end[2 * j], end[2 * j + 1]];
            let phi = (0..4).map(|a| shape[a] * values[a]).sum();
            let dphi = (0..4).map(|a| slope[a] * values[a]).sum();
            each(j, phi, dphi);
        }
    }

    /// Calls `each(j, phi_j, dphi_j/dx, d2phi_j/dx2)` for every kept mode j at `at`: the
    /// shapes and slopes of [`Girder::for_each_shape`] and their curvature \[1/m^2\], linear
    /// along each element (what the plant's exact Jacobian differentiates a moving point's
    /// deflection rate with).
    pub fn for_each_shape_derivative(
        &self,
        at: &GirderPoint,
        mut each: impl FnMut(usize, f64, f64, f64),
    ) {
        let (t, h) = (at.fraction, at.length);
        let curvature = [
            (-6.0 + 12.0 * t) / (h * h),
            (-4.0 + 6.0 * t) / h,
            (6.0 - 12.0 * t) / (h * h),
            (6.0 * t - 2.0) / h,
        ];
        let modes = self.modes();
        let start = &self.nodal[at.element * modes * 2..][..modes * 2];
        let end = &self.nodal[(at.element + 1) * modes * 2..][..modes * 2];
        self.for_each_shape(at, |j, phi, dphi| {
            let values = [start[2 * j], start[2 * j + 1], end[2 * j], end[2 * j + 1]];
            each(j, phi, dphi, (0..4).map(|a| curvature[a] * values[a]).sum());
        });
    }
}

/// Elements per span: eight for every mode, at least sixteen.
fn elements_per_span(modes_per_span: usize) -> usize {
    (8 * modes_per_span).max(16)
}

/// The consistent mass and the stiffness matrix of a beam element of length `h` \[m\], dofs
/// (w_1, w_1', w_2, w_2').
fn element_matrices(h: f64, mass_per_length: f64, ei: f64) -> ([[f64; 4]; 4], [[f64; 4]; 4]) {
    let m = mass_per_length * h / 420.0;
    let k = ei / (h * h * h);
    let (h2, h) = (h * h, h);
    let mass = [
        [156.0 * m, 22.0 * h * m, 54.0 * m, -13.0 * h * m],
        [22.0 * h * m, 4.0 * h2 * m, 13.0 * h * m, -3.0 * h2 * m],
        [54.0 * m, 13.0 * h * m, 156.0 * m, -22.0 * h * m],
        [-13.0 * h * m, -3.0 * h2 * m, -22.0 * h * m, 4.0 * h2 * m],
    ];
    let stiffness = [
        [12.0 * k, 6.0 * h * k, -12.0 * k, 6.0 * h * k],
        [6.0 * h * k, 4.0 * h2 * k, -6.0 * h * k, 2.0 * h2 * k],
        [-12.0 * k, -6.0 * h * k, 12.0 * k, -6.0 * h * k],
        [6.0 * h * k, 2.0 * h2 * k, -6.0 * h * k, 4.0 * h2 * k],
    ];
    (mass, stiffness)
}

#[cfg(test)]
mod tests {
    use super::*;

    const EI: f64 = 2e5;
    const MU: f64 = 40.0;

    fn omega(lambda: f64, length: f64) -> f64 {
        (lambda / length).powi(2) * (EI / MU).sqrt()
    }

    /// One span is a simply supported beam: omega_n = (n pi / L)^2 sqrt(EI / mu). Two equal
    /// spans: the first mode is antisymmetric, each span a simply supported beam (pi); the
    /// second symmetric, each span pinned at its end and clamped at the pier (lambda = 3.92660,
    /// the root of tan lambda = tanh lambda).
    #[test]
    fn the_frequencies_are_those_of_the_beams_closed_forms() {
        let one = Girder::new(&[3.0], MU, EI, 6).unwrap();
        for (n, w) in one.frequencies().iter().enumerate() {
            let exact = omega((n + 1) as f64 * std::f64::consts::PI, 3.0);
            let tolerance = if n == 0 { 1e-7 } else { 3e-5 };
            assert!((w / exact - 1.0).abs() < tolerance, "mode {}: {w} {exact}", n + 1);
        }
        let two = Girder::new(&[2.5, 2.5], MU, EI, 4).unwrap();
        assert_eq!(two.modes(), 8);
        let w = two.frequencies();
        assert!((w[0] / omega(std::f64::consts::PI, 2.5) - 1.0).abs() < 1e-6, "{}", w[0]);
        assert!((w[1] / omega(3.926_602_312_047_919, 2.5) - 1.0).abs() < 1e-6, "{}", w[1]);
    }

    /// Unit modal mass: the kinetic energy of a mode's shape integrated over the girder,
    /// mu * integral(phi_i phi_j) = delta_ij, by Simpson's rule on the interpolated shapes; the
    /// shape is zero at the piers and its slope continuous across them.
    #[test]
    fn the_modes_have_unit_modal_mass_and_are_orthogonal() {
        let g = Girder::new(&[2.0, 3.0, 2.5], MU, EI, 3).unwrap();
        let n = 30_000;
        let dx = g.length() / n as f64;
        let modes = g.modes();
        let mut products = vec![0.0; modes * modes];
        for k in 0..=n {
            let weight = if k == 0 || k == n {
                1.0
            } else if k % 2 == 1 {
                4.0
            } else {
                2.0
            };
            let mut phi = vec![0.0; modes];
            g.for_each_shape(&g.locate(k as f64 * dx), |j, p, _| phi[j] = p);
            for i in 0..modes {
                for j in 0..modes {
                    products[i * modes + j] += weight * dx / 3.0 * MU * phi[i] * phi[j];
                }
            }
        }
        for i in 0..modes {
            for j in 0..modes {
                let expected = if i == j { 1.0 } else { 0.0 };
                assert!((products[i * modes + j] - expected).abs() < 1e-3, "{i} {j}");
            }
        }
        for pier in [0.0, 2.0, 5.0, 7.5] {
            g.for_each_shape(&g.locate(pier), |j, p, _| assert!(p.abs() < 1e-12, "{j} {p}"));
            let (mut before, mut after) = (vec![0.0; modes], vec![0.0; modes]);
            g.for_each_shape(&g.locate(pier - 1e-9), |j, _, s| before[j] = s);
            g.for_each_shape(&g.locate(pier + 1e-9), |j, _, s| after[j] = s);
            for j in 0..modes {
                assert!((before[j] - after[j]).abs() < 1e-6 * before[j].abs().max(1.0), "{pier}");
            }
        }
    }
}
