//! Bicubic spline interpolation on a rectilinear grid, with the partial derivatives of the
//! interpolant itself (used by the look-up-table magnet, paper Figs. 3-6).
//!
//! # Scheme
//! The interpolant is the tensor product of cubic splines with not-a-knot end conditions
//! (de Boor): it is C2 in each variable, reproduces bicubic polynomials exactly and is of
//! fourth order on smooth data, also near the edges of the table (a natural spline's zero
//! curvature at the ends would be wrong for F ~ 1/delta^2 at small gaps).
//!
//! It is built as a piecewise bicubic Hermite interpolant whose node slopes are the spline
//! slopes: `f_x` from splines along x through every grid column, `f_y` along y, and the twist
//! `f_xy` from splines along y through `f_x` (the 1-D spline operators act on different
//! indices and commute, so this is the tensor-product spline). Each cell stores its 16
//! monomial coefficients in local coordinates `u, v` in [0, 1], so an evaluation is a cell
//! look-up (O(1) on uniform axes) and a Horner scheme, without allocation.

/// One axis of the grid: strictly increasing nodes.
#[derive(Debug, Clone)]
pub(crate) struct Axis {
    nodes: Vec<f64>,
    inv_steps: Vec<f64>,
    /// `Some(1/h)` if the nodes are uniformly spaced (to 1e-9 relative).
    uniform: Option<f64>,
}

impl Axis {
    /// At least 2 strictly increasing finite nodes (the caller checks).
    pub(crate) fn new(nodes: &[f64]) -> Axis {
        debug_assert!(nodes.len() >= 2 && nodes.windows(2).all(|w| w[1] > w[0]));
        let inv_steps: Vec<f64> = nodes.windows(2).map(|w| 1.0 / (w[1] - w[0])).collect();
        let n = nodes.len();
        let mean = (nodes[n - 1] - nodes[0]) / (n - 1) as f64;
        let uniform = nodes
            .windows(2)
            .all(|w| ((w[1] - w[0]) - mean).abs() <= 1e-9 * mean)
            .then_some(1.0 / mean);
        Axis { nodes: nodes.to_vec(), inv_steps, uniform }
    }

    pub(crate) fn min(&self) -> f64 {
        self.nodes[0]
    }

    pub(crate) fn max(&self) -> f64 {
        self.nodes[self.nodes.len() - 1]
    }

    /// Cell index `k` and local coordinate `u = (x - x_k) / h_k` for `x` in `[min, max]`;
    /// `u = 0` exactly at every node but the last.
    #[inline]
    pub(crate) fn locate(&self, x: f64) -> (usize, f64) {
        let last = self.nodes.len() - 2;
        let mut k = match self.uniform {
            Some(inv) => (((x - self.nodes[0]) * inv) as usize).min(last),
            None => self.nodes[1..=last].partition_point(|&n| n <= x),
        };
        if k < last && x >= self.nodes[k + 1] {
            k += 1;
        } else if k > 0 && x < self.nodes[k] {
            k -= 1;
        }
        (k, (x - self.nodes[k]) * self.inv_steps[k])
    }

    /// 1/h_k of cell `k`.
    #[inline]
    pub(crate) fn inv_step(&self, k: usize) -> f64 {
        self.inv_steps[k]
    }
}

/// Slopes of the not-a-knot cubic spline through `(x_i, y_i)`, `x` strictly increasing,
/// `n >= 4`. Solves the tridiagonal slope equations (de Boor, "A Practical Guide to Splines",
/// CUBSPL) by elimination without pivoting.
pub(crate) fn spline_slopes(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    assert!(n >= 4 && y.len() == n);
    let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
    let d: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
    // Row i: sub[i] s[i-1] + diag[i] s[i] + sup[i] s[i+1] = rhs[i].
    let mut sub = vec![0.0; n];
    let mut diag = vec![0.0; n];
    let mut sup = vec![0.0; n];
    let mut rhs = vec![0.0; n];
    // Not-a-knot at the left end: the third derivative is continuous at x_1.
    diag[0] = h[1];
    sup[0] = h[0] + h[1];
    rhs[0] = ((h[0] + 2.0 * (h[0] + h[1])) * h[1] * d[0] + h[0] * h[0] * d[1]) / (h[0] + h[1]);
    for i in 1..n - 1 {
        sub[i] = h[i];
        diag[i] = 2.0 * (h[i - 1] + h[i]);
        sup[i] = h[i - 1];
        rhs[i] = 3.0 * (h[i] * d[i - 1] + h[i - 1] * d[i]);
    }
    // Not-a-knot at the right end (mirror image of the left one).
    let (g0, g1) = (h[n - 2], h[n - 3]);
    sub[n - 1] = g0 + g1;
    diag[n - 1] = g1;
    rhs[n - 1] = ((g0 + 2.0 * (g0 + g1)) * g1 * d[n - 2] + g0 * g0 * d[n - 3]) / (g0 + g1);
    // Forward elimination.
    for i in 1..n {
        let m = sub[i] / diag[i - 1];
        diag[i] -= m * sup[i - 1];
        rhs[i] -= m * rhs[i - 1];
    }
    let mut s = vec![0.0; n];
    s[n - 1] = rhs[n - 1] / diag[n - 1];
    for i in (0..n - 1).rev() {
        s[i] = (rhs[i] - sup[i] * s[i + 1]) / diag[i];
    }
    s
}

/// Monomial coefficients `c[4 i + j]` of `u^i v^j` for every cell of the tensor-product spline
/// through `values[i * ny + j] = f(x_i, y_j)`; cells are numbered `kx * (ny - 1) + ky`.
pub(crate) fn cell_coefficients(x: &[f64], y: &[f64], values: &[f64]) -> Vec<[f64; 16]> {
    let (nx, ny) = (x.len(), y.len());
    assert_eq!(values.len(), nx * ny);
    let at = |i: usize, j: usize| i * ny + j;
    let mut fx = vec![0.0; nx * ny];
    let mut fy = vec![0.0; nx * ny];
    let mut fxy = vec![0.0; nx * ny];
    let mut column = vec![0.0; nx];
    for j in 0..ny {
        for i in 0..nx {
            column[i] = values[at(i, j)];
        }
        for (i, s) in spline_slopes(x, &column).into_iter().enumerate() {
            fx[at(i, j)] = s;
        }
    }
    for i in 0..nx {
        let row = &values[at(i, 0)..at(i, 0) + ny];
        fy[at(i, 0)..at(i, 0) + ny].copy_from_slice(&spline_slopes(y, row));
        let row = &fx[at(i, 0)..at(i, 0) + ny];
        fxy[at(i, 0)..at(i, 0) + ny].copy_from_slice(&spline_slopes(y, row));
    }
    // Hermite -> monomial on [0, 1]: coefficients of 1, t, t^2, t^3 from (p0, p1, m0, m1).
    const M: [[f64; 4]; 4] = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [-3.0, 3.0, -2.0, -1.0],
        [2.0, -2.0, 1.0, 1.0],
    ];
    let mut cells = Vec::with_capacity((nx - 1) * (ny - 1));
    for kx in 0..nx - 1 {
        let hx = x[kx + 1] - x[kx];
        for ky in 0..ny - 1 {
            let hy = y[ky + 1] - y[ky];
            // g[a][b]: a over (f(x0), f(x1), hx f_x(x0), hx f_x(x1)), b likewise in y.
            let mut g = [[0.0; 4]; 4];
            for (a, (di, sx)) in [(0, 1.0), (1, 1.0), (0, hx), (1, hx)].into_iter().enumerate() {
                for (b, (dj, sy)) in [(0, 1.0), (1, 1.0), (0, hy), (1, hy)].into_iter().enumerate()
                {
                    let k = at(kx + di, ky + dj);
                    g[a][b] = match (a >= 2, b >= 2) {
                        (false, false) => values[k],
                        (true, false) => sx * fx[k],
                        (false, true) => sy * fy[k],
                        (true, true) => sx * sy * fxy[k],
                    };
                }
            }
            // c = M g M^T.
            let mut c = [0.0; 16];
            for i in 0..4 {
                for j in 0..4 {
                    let mut sum = 0.0;
                    for (a, ga) in g.iter().enumerate() {
                        for (b, gab) in ga.iter().enumerate() {
                            sum += M[i][a] * gab * M[j][b];
                        }
                    }
                    c[4 * i + j] = sum;
                }
            }
            cells.push(c);
        }
    }
    cells
}

/// Value and local partial derivatives `(p, dp/du, dp/dv)` of one cell's bicubic at `(u, v)`.
#[inline]
pub(crate) fn eval_cell(c: &[f64; 16], u: f64, v: f64) -> (f64, f64, f64) {
    let mut a = [0.0; 4];
    let mut av = [0.0; 4];
    for i in 0..4 {
        let r = &c[4 * i..4 * i + 4];
        a[i] = ((r[3] * v + r[2]) * v + r[1]) * v + r[0];
        av[i] = (3.0 * r[3] * v + 2.0 * r[2]) * v + r[1];
    }
    let p = ((a[3] * u + a[2]) * u + a[1]) * u + a[0];
    let pu = (3.0 * a[3] * u + 2.0 * a[2]) * u + a[1];
    let pv = ((av[3] * u + av[2]) * u + av[1]) * u + av[0];
    (p, pu, pv)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bicubic polynomial and its partial derivatives.
    fn poly(x: f64, y: f64) -> (f64, f64, f64) {
        let f = 1.0 + 2.0 * x - 0.5 * y + 0.3 * x * x * x - 0.7 * x * x * y
            + 0.2 * x * y * y * y
            + 0.1 * x * x * x * y * y * y
            - y * y;
        let fx = 2.0 + 0.9 * x * x - 1.4 * x * y + 0.2 * y * y * y + 0.3 * x * x * y * y * y;
        let fy = -0.5 - 0.7 * x * x + 0.6 * x * y * y + 0.3 * x * x * x * y * y - 2.0 * y;
        (f, fx, fy)
    }

    fn evaluate(
        xa: &Axis,
        ya: &Axis,
        ny: usize,
        cells: &[[f64; 16]],
        x: f64,
        y: f64,
    ) -> (f64, f64, f64) {
        let (kx, u) = xa.locate(x);
        let (ky, v) = ya.locate(y);
        let (p, pu, pv) = eval_cell(&cells[kx * (ny - 1) + ky], u, v);
        (p, pu * xa.inv_step(kx), pv * ya.inv_step(ky))
    }

    #[test]
    fn reproduces_bicubic_polynomials_on_non_uniform_grids() {
        let x = [-1.0, -0.6, 0.1, 0.3, 1.0, 1.7];
        let y = [0.0, 0.25, 0.5, 1.1, 1.3, 2.0, 2.2];
        let vals: Vec<f64> =
            x.iter().flat_map(|&xi| y.iter().map(move |&yj| poly(xi, yj).0)).collect();
        let cells = cell_coefficients(&x, &y, &vals);
        let (xa, ya) = (Axis::new(&x), Axis::new(&y));
        assert!(xa.uniform.is_none());
        for i in 0..=40 {
            for j in 0..=40 {
                let (px, py) = (-1.0 + 2.7 * i as f64 / 40.0, 2.2 * j as f64 / 40.0);
                let (f, fx, fy) = evaluate(&xa, &ya, y.len(), &cells, px, py);
                let (ef, efx, efy) = poly(px, py);
                assert!((f - ef).abs() < 1e-12, "f at {px} {py}: {f} vs {ef}");
                assert!((fx - efx).abs() < 1e-11, "fx at {px} {py}: {fx} vs {efx}");
                assert!((fy - efy).abs() < 1e-11, "fy at {px} {py}: {fy} vs {efy}");
            }
        }
    }

    #[test]
    fn spline_is_c2_across_knots() {
        let x: Vec<f64> = (0..8).map(|i| i as f64 * 0.5).collect();
        let y: Vec<f64> = x.iter().map(|&t: &f64| (1.3 * t).sin() + 1.0 / (1.0 + t)).collect();
        let s = spline_slopes(&x, &y);
        // Second derivative at the ends of adjacent cells from the Hermite form.
        let second = |k: usize, at_end: bool| {
            let h = x[k + 1] - x[k];
            let d = (y[k + 1] - y[k]) / h;
            if at_end {
                (2.0 * s[k] + 4.0 * s[k + 1] - 6.0 * d) / h
            } else {
                (6.0 * d - 4.0 * s[k] - 2.0 * s[k + 1]) / h
            }
        };
        for k in 1..x.len() - 1 {
            assert!((second(k - 1, true) - second(k, false)).abs() < 1e-12, "knot {k}");
        }
    }

    #[test]
    fn locate_hits_nodes_exactly() {
        let nodes: Vec<f64> = (0..56).map(|j| (0.5 + 0.1 * j as f64) * 1e-3).collect();
        let ax = Axis::new(&nodes);
        assert!(ax.uniform.is_some());
        for (j, &n) in nodes.iter().enumerate() {
            let (k, u) = ax.locate(n);
            if j < nodes.len() - 1 {
                assert_eq!((k, u), (j, 0.0));
            } else {
                assert_eq!(k, j - 1);
                assert!((u - 1.0).abs() < 1e-12);
            }
        }
    }
}
