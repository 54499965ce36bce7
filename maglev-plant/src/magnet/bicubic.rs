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
//! indices and commute, so this is the tensor-product spline). [`cell_coefficients`] gives
//! each cell's 16 monomial coefficients in local coordinates `u, v` in \[0, 1\].
//!
//! # Evaluation
//! For evaluation ([`CellPair`]) the coefficients are rescaled to the offsets `x - x_k`,
//! `y - y_l` from the cell's lower nodes (exact node values, so the offset is exactly 0 at a
//! node), so that the polynomial's partial derivatives are those of the interpolant without
//! scaling, and those of two functions on the same grid (F and psi) are interleaved into one
//! 256-byte block and evaluated together, two lanes at a time. An evaluation is a cell
//! look-up ([`Axis::guess`]: O(1) on uniform axes; binary search otherwise) and a Horner
//! scheme in both directions that gets the value and both partial derivatives from shared
//! partial sums, without allocation.

/// One cell `[x_k, x_{k+1})` of an axis, as the look-up needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(16))]
struct AxisCell {
    /// Lower node x_k (exact: the offset `x - x_k` is 0 at the node).
    node: f64,
    /// Upper node x_{k+1}.
    to: f64,
}

/// One axis of the grid: strictly increasing nodes.
#[derive(Debug, Clone)]
pub(crate) struct Axis {
    cells: Vec<AxisCell>,
    min: f64,
    max: f64,
    /// `1/h` if the nodes are uniformly spaced (to 1e-9 relative), else 0. The cell of `x` is
    /// first guessed as `floor((x - min) / h)` (cell 0 on a non-uniform axis); if rounding
    /// (near a node) or the non-uniform spacing make the guess wrong, a binary search finds it.
    inv_spacing: f64,
}

impl Axis {
    /// At least 2 strictly increasing finite nodes (the caller checks).
    pub(crate) fn new(nodes: &[f64]) -> Axis {
        debug_assert!(nodes.len() >= 2 && nodes.windows(2).all(|w| w[1] > w[0]));
        let n = nodes.len();
        let cells = nodes.windows(2).map(|w| AxisCell { node: w[0], to: w[1] }).collect();
        let mean = (nodes[n - 1] - nodes[0]) / (n - 1) as f64;
        let uniform = nodes.windows(2).all(|w| ((w[1] - w[0]) - mean).abs() <= 1e-9 * mean);
        Axis {
            cells,
            min: nodes[0],
            max: nodes[n - 1],
            inv_spacing: if uniform { 1.0 / mean } else { 0.0 },
        }
    }

    #[inline]
    pub(crate) fn min(&self) -> f64 {
        self.min
    }

    #[inline]
    pub(crate) fn max(&self) -> f64 {
        self.max
    }

    /// Whether the nodes are uniformly spaced (O(1) look-up).
    #[cfg(test)]
    pub(crate) fn is_uniform(&self) -> bool {
        self.inv_spacing > 0.0
    }

    /// Cell index `k` and offset `x - x_k` for `x` in `[min, max]`: `x_k <= x < x_{k+1}` (the
    /// last cell also takes `x = max`), so the offset is 0 exactly at every node but the last.
    /// Outside `[min, max]` the first or the last cell (extrapolation); NaN gives a NaN offset.
    #[inline]
    pub(crate) fn locate(&self, x: f64) -> (usize, f64) {
        match self.guess(x) {
            Some(found) => found,
            None => self.search(x),
        }
    }

    /// [`Axis::locate`] in O(1) for `x` in `[min, max)` if the guessed cell is that of `x`, else
    /// `None`: always for `x` outside `[min, max)` or NaN, so `Some` also says that `x` is
    /// inside; on a uniform axis within rounding of a node; on a non-uniform axis outside the
    /// first cell.
    #[inline(always)]
    pub(crate) fn guess(&self, x: f64) -> Option<(usize, f64)> {
        let k = lanes::truncate((x - self.min) * self.inv_spacing);
        let c = self.cells.get(k)?;
        // `x - x_k >= 0` exactly if `x >= x_k` (gradual underflow); false for NaN.
        let s = x - c.node;
        (s >= 0.0 && x < c.to).then_some((k, s))
    }

    /// [`Axis::locate`] by binary search.
    #[cold]
    #[inline(never)]
    fn search(&self, x: f64) -> (usize, f64) {
        let k = self.cells[1..].partition_point(|c| c.node <= x);
        (k, x - self.cells[k].node)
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

pub(crate) use lanes::Pair;

/// Two numbers, one per interpolated function (F and psi of the table magnet), computed
/// together: a `Pair` is a `wide::f64x2` (one SSE2 register on x86_64, two scalars where the
/// target has no two-lane vectors), so every operation is one two-lane instruction. The plain
/// `[f64; 2]` left the pairing to the compiler, which does it differently and cost 9 % of the
/// straight ride (BENCHMARKS.md, "SIMD and unsafe"). IEEE arithmetic without fused
/// multiply-add (`wide`'s own `mul_add` fuses where the target has FMA, so it is not used),
/// so the results are those of the scalar code, bit for bit.
mod lanes {
    use wide::f64x2;

    /// `t` rounded toward zero for `-1 < t < 2^63`; `t <= -1` gives values `>= 2^63` (an
    /// index no table has), NaN gives 0.
    #[inline(always)]
    pub(crate) fn truncate(t: f64) -> usize {
        t as i64 as usize
    }

    #[derive(Debug, Clone, Copy)]
    #[repr(transparent)]
    pub(crate) struct Pair(f64x2);

    impl Pair {
        #[inline(always)]
        pub(crate) fn new(a: f64, b: f64) -> Pair {
            Pair(f64x2::new([a, b]))
        }

        /// `(a, b)`.
        #[inline(always)]
        pub(crate) fn lanes(self) -> (f64, f64) {
            let [a, b] = self.0.to_array();
            (a, b)
        }

        /// `self * s + b`, element-wise (a multiplication, then an addition).
        #[inline(always)]
        pub(crate) fn mul_add(self, s: f64, b: Pair) -> Pair {
            Pair(self.0 * f64x2::splat(s) + b.0)
        }

        #[inline(always)]
        pub(crate) fn add(self, b: Pair) -> Pair {
            Pair(self.0 + b.0)
        }

        #[inline(always)]
        pub(crate) fn scale(self, s: f64) -> Pair {
            Pair(self.0 * f64x2::splat(s))
        }

        /// `(self.a, b.a)`: the first lanes of both.
        #[inline(always)]
        pub(crate) fn firsts(self, b: Pair) -> Pair {
            Pair::new(self.0.as_array_ref()[0], b.0.as_array_ref()[0])
        }

        /// `(self.b, b.b)`: the second lanes of both.
        #[inline(always)]
        pub(crate) fn seconds(self, b: Pair) -> Pair {
            Pair::new(self.0.as_array_ref()[1], b.0.as_array_ref()[1])
        }
    }
}

/// Cubic `((r3 t + r2) t + r1) t + r0` and its derivative `(3 r3 t + 2 r2) t + r1` by Horner's
/// scheme with the derivative from the same partial sums: `b1 = r3 t + r2`, `b0 = b1 t + r1`,
/// value `b0 t + r0`, derivative `(r3 t + b1) t + b0`.
#[inline(always)]
fn cubic_and_slope(r: &[Pair; 4], t: f64) -> (Pair, Pair) {
    let r3t = r[3].scale(t);
    let b1 = r3t.add(r[2]);
    let b0 = b1.mul_add(t, r[1]);
    (b0.mul_add(t, r[0]), r3t.add(b1).mul_add(t, b0))
}

/// The bicubics of two functions in one cell `[x_k, x_{k+1}] x [y_l, y_{l+1}]`, in the
/// offsets `s = x - x_k`, `t = y - y_l`: `c[i][j] = [a_ij, b_ij]` multiplies `s^i t^j`, so the
/// partial derivatives of the polynomial are those of the interpolant. 256 bytes, four cache
/// lines.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
pub(crate) struct CellPair {
    c: [[Pair; 4]; 4],
}

impl CellPair {
    /// Interleaves two cells of [`cell_coefficients`] (coefficients of `u^i v^j`, `u = s / hx`,
    /// `v = t / hy`) of a cell of size `hx` by `hy`.
    pub(crate) fn new(a: &[f64; 16], b: &[f64; 16], hx: f64, hy: f64) -> CellPair {
        let (ix, iy) = (1.0 / hx, 1.0 / hy);
        let (px, py) = ([1.0, ix, ix * ix, ix * ix * ix], [1.0, iy, iy * iy, iy * iy * iy]);
        CellPair {
            c: std::array::from_fn(|i| {
                std::array::from_fn(|j| {
                    let k = 4 * i + j;
                    let scale = px[i] * py[j];
                    Pair::new(a[k] * scale, b[k] * scale)
                })
            }),
        }
    }

    /// The largest magnitudes of the coefficients of the two bicubics (infinite if one is
    /// NaN).
    pub(crate) fn largest(&self) -> (f64, f64) {
        let magnitude = |x: f64| if x.is_nan() { f64::INFINITY } else { x.abs() };
        self.c.iter().flatten().fold((0.0f64, 0.0f64), |(fa, fb), p| {
            let (a, b) = p.lanes();
            (fa.max(magnitude(a)), fb.max(magnitude(b)))
        })
    }

    /// The second partial derivatives `(d²p/ds², d²p/(ds dt), d²p/dt²)` of both bicubics at
    /// offsets `(s, t)`, straightforwardly (the Jacobians need them, not the integration).
    pub(crate) fn second_derivatives(&self, s: f64, t: f64) -> ([f64; 2], [f64; 2], [f64; 2]) {
        let c = |i: usize, j: usize| {
            let (a, b) = self.c[i][j].lanes();
            [a, b]
        };
        let lanes = |f: &dyn Fn(usize) -> f64| [f(0), f(1)];
        let row =
            |i: usize, k: usize| c(i, 0)[k] + t * (c(i, 1)[k] + t * (c(i, 2)[k] + t * c(i, 3)[k]));
        let slope = |i: usize, k: usize| c(i, 1)[k] + t * (2.0 * c(i, 2)[k] + 3.0 * t * c(i, 3)[k]);
        let curve = |i: usize, k: usize| 2.0 * c(i, 2)[k] + 6.0 * t * c(i, 3)[k];
        let ss = lanes(&|k| 2.0 * row(2, k) + 6.0 * s * row(3, k));
        let st = lanes(&|k| slope(1, k) + s * (2.0 * slope(2, k) + 3.0 * s * slope(3, k)));
        let tt = lanes(&|k| curve(0, k) + s * (curve(1, k) + s * (curve(2, k) + s * curve(3, k))));
        (ss, st, tt)
    }

    /// Values and partial derivatives `(p, dp/ds, dp/dt)` of both bicubics at offsets
    /// `(s, t)`: Horner in t for the four rows (value and slope), then in s.
    #[inline(always)]
    pub(crate) fn eval(&self, s: f64, t: f64) -> (Pair, Pair, Pair) {
        let (a0, d0) = cubic_and_slope(&self.c[0], t);
        let (a1, d1) = cubic_and_slope(&self.c[1], t);
        let (a2, d2) = cubic_and_slope(&self.c[2], t);
        let (a3, d3) = cubic_and_slope(&self.c[3], t);
        let (p, ps) = cubic_and_slope(&[a0, a1, a2, a3], s);
        let pt = d3.mul_add(s, d2).mul_add(s, d1).mul_add(s, d0);
        (p, ps, pt)
    }
}

/// The bicubics of a [`CellPair`] laid out for [`PlantCell::eval`], which needs only the value
/// of the first one and the partial derivatives of the second (F, dpsi/dtheta, dpsi/ddelta for
/// the plant of the simulation): `a[j] = [[a_0j, a_1j], [a_2j, a_3j]]` multiplies `s^i t^j` for
/// the rows `i = 0..3`, `b` likewise. One `a[j]` is 32 contiguous bytes, the four rows of
/// coefficient j as two lane pairs. The coefficients are those of
/// the `CellPair`, bit for bit. 256 bytes, four cache lines.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
pub(crate) struct PlantCell {
    a: [[Pair; 2]; 4],
    b: [[Pair; 2]; 4],
}

impl PlantCell {
    /// The coefficients of `cell`, rearranged.
    pub(crate) fn new(cell: &CellPair) -> PlantCell {
        let c = &cell.c;
        PlantCell {
            a: std::array::from_fn(|j| [0, 1].map(|h| c[2 * h][j].firsts(c[2 * h + 1][j]))),
            b: std::array::from_fn(|j| [0, 1].map(|h| c[2 * h][j].seconds(c[2 * h + 1][j]))),
        }
    }

    /// Rows `2h, 2h + 1` of `r` as the four coefficients of their cubics in t.
    #[inline(always)]
    fn rows(r: &[[Pair; 2]; 4], h: usize) -> [Pair; 4] {
        [r[0][h], r[1][h], r[2][h], r[3][h]]
    }

    /// `(p_a, dp_b/ds, dp_b/dt)` at offsets `(s, t)`, bit for bit the first lane of the value
    /// and the second lanes of the derivatives of [`CellPair::eval`]: the same operations on
    /// the same numbers, without those whose results are not returned. The four rows in t two
    /// at a time (values of `a`; values and slopes of `b`), then [`PlantCell::finish`] in s.
    #[inline(always)]
    pub(crate) fn eval(&self, s: f64, t: f64) -> (f64, f64, f64) {
        let horner = |r: &[Pair; 4]| r[3].scale(t).add(r[2]).mul_add(t, r[1]).mul_add(t, r[0]);
        let (a01, a23) = (horner(&Self::rows(&self.a, 0)), horner(&Self::rows(&self.a, 1)));
        let (b01, d01) = cubic_and_slope(&Self::rows(&self.b, 0), t);
        let (b23, d23) = cubic_and_slope(&Self::rows(&self.b, 1), t);
        Self::finish(s, [a01, a23], [b01, b23], [d01, d23])
    }

    /// The cubics in s from the rows' values in t: `a` and `b` (rows 0, 1 and rows 2, 3) and
    /// the t-slopes `d` of `b`'s rows. Horner in s on the lanes (value of a, t-slope of b), and
    /// the slope of b's cubic in s as `cubic_and_slope` computes it.
    #[inline(always)]
    fn finish(
        s: f64,
        [a01, a23]: [Pair; 2],
        [b01, b23]: [Pair; 2],
        [d01, d23]: [Pair; 2],
    ) -> (f64, f64, f64) {
        let (x0, x1) = (a01.firsts(d01), a01.seconds(d01));
        let (x2, x3) = (a23.firsts(d23), a23.seconds(d23));
        let (p, pt) = x3.mul_add(s, x2).mul_add(s, x1).mul_add(s, x0).lanes();
        let ((_, b1), (b2, b3)) = (b01.lanes(), b23.lanes());
        let b3s = b3 * s;
        let c1 = b3s + b2;
        let c0 = c1 * s + b1;
        let ps = (b3s + c1) * s + c0;
        (p, ps, pt)
    }
}

#[cfg(test)]
pub(crate) mod tests {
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

    /// The straightforward evaluation of one cell's bicubic in the local coordinates `u, v`
    /// (the coefficients of [`cell_coefficients`]): Horner in v for every row and its
    /// v-derivative `(3 r3 v + 2 r2) v + r1`, then in u. Returns `(p, dp/du, dp/dv)`.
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

    /// The cell `k` of `x` by binary search over the nodes (`x_k <= x < x_{k+1}`, the first
    /// cell below the nodes, the last one from `x_{n-2}` on), `u = (x - x_k) / h_k` and `1/h_k`.
    pub(crate) fn locate_by_search(nodes: &[f64], x: f64) -> (usize, f64, f64) {
        let last = nodes.len() - 2;
        let k = nodes[1..=last].partition_point(|&n| n <= x);
        let inv = 1.0 / (nodes[k + 1] - nodes[k]);
        (k, (x - nodes[k]) * inv, inv)
    }

    /// The straightforward evaluation of the spline of [`cell_coefficients`] `cells` on the
    /// grid `x`, `y` at `(px, py)`: `(f, df/dx, df/dy)`.
    pub(crate) fn reference_eval(
        x: &[f64],
        y: &[f64],
        cells: &[[f64; 16]],
        px: f64,
        py: f64,
    ) -> (f64, f64, f64) {
        let (kx, u, ix) = locate_by_search(x, px);
        let (ky, v, iy) = locate_by_search(y, py);
        let (p, pu, pv) = eval_cell(&cells[kx * (y.len() - 1) + ky], u, v);
        (p, pu * ix, pv * iy)
    }

    /// The neighbouring double of finite `x` above or below.
    pub(crate) fn next_float(x: f64, up: bool) -> f64 {
        assert!(x.is_finite());
        if x == 0.0 {
            let tiny = f64::from_bits(1);
            return if up { tiny } else { -tiny };
        }
        let b = x.to_bits();
        f64::from_bits(if (x > 0.0) == up { b + 1 } else { b - 1 })
    }

    /// Deterministic pseudo-random numbers in [0, 1) (xorshift64).
    pub(crate) fn uniform_numbers(seed: u64) -> impl FnMut() -> f64 {
        let mut state = seed;
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// Points on an axis for tests: the ends, every node and its neighbours within a few ulps
    /// and 1e-12 of the span, and `random` uniformly distributed ones; all in `[min, max]`.
    pub(crate) fn test_points(
        nodes: &[f64],
        random: usize,
        next: &mut impl FnMut() -> f64,
    ) -> Vec<f64> {
        let (lo, hi) = (nodes[0], nodes[nodes.len() - 1]);
        let mut xs = vec![lo, hi];
        for &n in nodes {
            let (mut below, mut above) = (n, n);
            for _ in 0..3 {
                below = next_float(below, false);
                above = next_float(above, true);
                xs.extend([below, above]);
            }
            xs.extend([n, n - 1e-12 * (hi - lo), n + 1e-12 * (hi - lo)]);
        }
        xs.extend((0..random).map(|_| lo + next() * (hi - lo)));
        xs.retain(|x| (lo..=hi).contains(x));
        xs
    }

    #[test]
    fn reproduces_bicubic_polynomials_on_non_uniform_grids() {
        let x = [-1.0, -0.6, 0.1, 0.3, 1.0, 1.7];
        let y = [0.0, 0.25, 0.5, 1.1, 1.3, 2.0, 2.2];
        // The second function: the polynomial with its arguments swapped.
        let swapped = |x: f64, y: f64| {
            let (f, fy, fx) = poly(y, x);
            (f, fx, fy)
        };
        let table = |f: &dyn Fn(f64, f64) -> (f64, f64, f64)| -> Vec<f64> {
            x.iter().flat_map(|&xi| y.iter().map(move |&yj| f(xi, yj).0)).collect()
        };
        let a = cell_coefficients(&x, &y, &table(&poly));
        let b = cell_coefficients(&x, &y, &table(&swapped));
        let ny = y.len();
        let cells: Vec<CellPair> = (0..a.len())
            .map(|k| {
                let (kx, ky) = (k / (ny - 1), k % (ny - 1));
                CellPair::new(&a[k], &b[k], x[kx + 1] - x[kx], y[ky + 1] - y[ky])
            })
            .collect();
        let (xa, ya) = (Axis::new(&x), Axis::new(&y));
        assert!(!xa.is_uniform() && !ya.is_uniform());
        for i in 0..=40 {
            for j in 0..=40 {
                let (px, py) = (-1.0 + 2.7 * i as f64 / 40.0, 2.2 * j as f64 / 40.0);
                let (kx, s) = xa.locate(px);
                let (ky, t) = ya.locate(py);
                let (p, ps, pt) = cells[kx * (ny - 1) + ky].eval(s, t);
                let got = [
                    (p.lanes().0, ps.lanes().0, pt.lanes().0),
                    (p.lanes().1, ps.lanes().1, pt.lanes().1),
                ];
                for ((f, fx, fy), (ef, efx, efy)) in
                    got.into_iter().zip([poly, swapped].map(|g| g(px, py)))
                {
                    assert!((f - ef).abs() < 1e-12, "f at {px} {py}: {f} vs {ef}");
                    assert!((fx - efx).abs() < 1e-11, "fx at {px} {py}: {fx} vs {efx}");
                    assert!((fy - efy).abs() < 1e-11, "fy at {px} {py}: {fy} vs {efy}");
                }
            }
        }
    }

    #[test]
    fn pair_evaluation_agrees_with_the_straightforward_one() {
        let mut next = uniform_numbers(0x9e37_79b9_7f4a_7c15);
        for n in 0..3000 {
            // Coefficients over several orders of magnitude and of both signs, cells of the
            // sizes of the default grid and of 1.
            let mut coefficients = || -> [f64; 16] {
                std::array::from_fn(|_| (next() - 0.5) * 10f64.powi((next() * 12.0) as i32 - 6))
            };
            let (a, b) = (coefficients(), coefficients());
            let (hx, hy) = [(100.0, 1e-4), (1.0, 1.0), (0.3, 7.0)][n % 3];
            let cell = CellPair::new(&a, &b, hx, hy);
            let (u, v) = match (next() * 4.0) as u32 {
                0 => (0.0, next()),
                1 => (1.0, 1.0 - next() * 1e-15),
                _ => (next(), next()),
            };
            let (s, t) = (u * hx, v * hy);
            let (p, ps, pt) = cell.eval(s, t);
            let lane = |x: Pair, l: usize| if l == 0 { x.lanes().0 } else { x.lanes().1 };
            for (l, c) in [a, b].iter().enumerate() {
                let (p, ps, pt) = (lane(p, l), lane(ps, l), lane(pt, l));
                let (ix, iy) = (1.0 / hx, 1.0 / hy);
                let (ep, epu, epv) = eval_cell(c, s * ix, t * iy);
                // Bounds of the rounding errors: sums of the terms' magnitudes.
                let sum: f64 = c.iter().map(|x| x.abs()).sum();
                let what = format!("u = {u}, v = {v}, h = {hx} {hy}, {c:?}");
                assert!((p - ep).abs() <= 1e-14 * sum, "{what}");
                assert!((ps - epu * ix).abs() <= 3e-14 * sum * ix, "{what}");
                assert!((pt - epv * iy).abs() <= 3e-14 * sum * iy, "{what}");
            }
        }
    }

    #[test]
    fn plant_cell_evaluation_is_that_of_the_pair_bit_for_bit() {
        let mut next = uniform_numbers(0xd1b5_4a32_d192_ed03);
        let bits = |x: f64| x.to_bits();
        for n in 0..20000 {
            let mut coefficients = || -> [f64; 16] {
                std::array::from_fn(|_| (next() - 0.5) * 10f64.powi((next() * 12.0) as i32 - 6))
            };
            let (a, b) = (coefficients(), coefficients());
            let (hx, hy) = [(100.0, 1e-4), (1.0, 1.0), (0.3, 7.0)][n % 3];
            let pair = CellPair::new(&a, &b, hx, hy);
            let plant = PlantCell::new(&pair);
            let (u, v) = match (next() * 6.0) as u32 {
                0 => (0.0, next()),
                1 => (next(), 0.0),
                2 => (1.0, 1.0 - next() * 1e-15),
                3 => (-next(), 1.0 + next()),
                _ => (next(), next()),
            };
            let (s, t) = (u * hx, v * hy);
            let (p, ps, pt) = pair.eval(s, t);
            let expected = (p.lanes().0, ps.lanes().1, pt.lanes().1);
            let got = plant.eval(s, t);
            assert_eq!(
                (bits(got.0), bits(got.1), bits(got.2)),
                (bits(expected.0), bits(expected.1), bits(expected.2)),
                "s = {s:e}, t = {t:e}: {got:?} vs {expected:?}"
            );
        }
    }

    #[test]
    fn locate_agrees_with_binary_search() {
        let decimal: Vec<f64> = (0..56).map(|j| (0.5 + 0.1 * j as f64) * 1e-3).collect();
        let coarse: Vec<f64> = (0..101).map(|i| -4000.0 + 100.0 * i as f64).collect();
        let odd: Vec<f64> = (0..30).map(|i| 0.3 * i as f64 - 1.7).collect();
        // Spacing uniform to 6e-10 relative: within the tolerance of 1e-9.
        let wobbly: Vec<f64> = (0..30).map(|i| i as f64 + 3e-10 * (i % 3) as f64).collect();
        let non_uniform = vec![-1.0, -0.6, 0.1, 0.3, 1.0, 1.7];
        let mut next = uniform_numbers(0x2545_f491_4f6c_dd1d);
        for (nodes, uniform) in
            [(decimal, true), (coarse, true), (odd, true), (wobbly, true), (non_uniform, false)]
        {
            let axis = Axis::new(&nodes);
            assert_eq!(axis.is_uniform(), uniform, "{nodes:?}");
            let (lo, hi) = (nodes[0], nodes[nodes.len() - 1]);
            let mut guessed = 0;
            for x in test_points(&nodes, 1000, &mut next) {
                let (k, _, _) = locate_by_search(&nodes, x);
                let expected = (k, x - nodes[k]);
                assert_eq!(axis.locate(x), expected, "x = {x:e}, {nodes:?}");
                if let Some(found) = axis.guess(x) {
                    assert_eq!(found, expected, "x = {x:e}, {nodes:?}");
                    guessed += 1;
                }
            }
            assert!(!uniform || guessed > 1000, "the O(1) look-up serves the most points");
            // Outside [min, max) and NaN: never guessed; located in the first and last cells
            // (extrapolation), NaN stays NaN.
            let outside = [lo - 1.0, next_float(lo, false), hi, hi + 1.0];
            for x in outside.into_iter().chain([f64::NEG_INFINITY, f64::INFINITY, f64::NAN]) {
                assert_eq!(axis.guess(x), None, "x = {x:e}, {nodes:?}");
            }
            let last = nodes.len() - 2;
            assert_eq!(axis.locate(hi), (last, hi - nodes[last]));
            assert_eq!(axis.locate(lo - 1.0), (0, (lo - 1.0) - lo));
            assert_eq!(axis.locate(f64::NEG_INFINITY).0, 0);
            assert_eq!(axis.locate(hi + 1.0), (last, hi + 1.0 - nodes[last]));
            assert_eq!(axis.locate(f64::INFINITY).0, last);
            assert!(axis.locate(f64::NAN).1.is_nan());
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
        assert!(ax.is_uniform());
        for (j, &n) in nodes.iter().enumerate() {
            let (k, s) = ax.locate(n);
            if j < nodes.len() - 1 {
                assert_eq!((k, s), (j, 0.0));
            } else {
                assert_eq!((k, s), (j - 1, n - nodes[j - 1]));
            }
        }
    }
}
