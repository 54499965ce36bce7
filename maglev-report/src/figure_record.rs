//! The rows a run's figures are drawn from, kept as the run goes and bounded whatever its
//! length: a figure is at most some hundred pixels wide, and the drawing keeps at most the
//! first, lowest, highest and last point of each pixel column ([`crate::downsample_min_max`]),
//! so a long run's figures need only the rows that can be one of those.
//!
//! [`FigureRecord`] keeps the columns a figure set draws ([`figure_quantities`]) and of their
//! rows: every one up to [`EXACT_ROWS`] (so the figures of a shorter run are those of all its
//! rows, to the byte); beyond that, per time bucket, the first and the last row and the rows
//! with the smallest and the largest value of every kept column (and the first row with a value
//! that is not a number, where a line breaks). The buckets split the time the rows span into
//! [`MIN_BUCKETS`] to twice as many equal parts (their width doubles as the run goes on), so a
//! figure's pixel column holds whole buckets but for the two at its edges, and its peaks are
//! those of all the rows. The straight ride's zoom window is thinned on its own, with buckets
//! of its own length, and keeps the rows just outside it, where its lines leave the plot.

use maglev_sim::{Column, Figures, Quantity, RecordedPoint, TimeSeries};

use crate::plot::StraightRideOptions;

/// Rows kept whole: a run with no more rows (about 33 s at 1 kHz) gets the figures of all its
/// rows. Above it, the rows are thinned.
pub const EXACT_ROWS: usize = 32_768;

/// The fewest time buckets the thinned rows are kept in; there are at most twice as many.
pub const MIN_BUCKETS: usize = 512;

/// Rows of an open bucket gathered before they are thinned.
const OPEN_ROWS: usize = 4096;

/// The most numbers the figures of a run may keep (160 MB); [`figure_memory_bound`] of a
/// scenario beyond it is refused by `maglev run` before it starts.
pub const MAX_FIGURE_VALUES: f64 = 2e7;

/// An upper bound of the numbers a [`FigureRecord`] of `figures` keeps at once for a run of
/// `rows` rows of a vehicle of `points` support magnets and joints: the drawn columns (the
/// figures' vehicle-wide ones and their per-point ones for each point) of every row up to
/// [`EXACT_ROWS`]; beyond, per bucket (at most twice [`MIN_BUCKETS`], and as many again for the
/// zoom window) the first and last row and two per drawn column, and an open bucket of
/// 4 096 rows. It does not grow with the run's length: the straight ride's figures of the
/// conveyor on rigid rails (25 columns) keep at most 2.8 M numbers however long it runs. It grows with
/// the drawn columns squared: figures of thousands of heads are refused.
pub fn figure_memory_bound(figures: Figures, rows: f64, points: usize) -> f64 {
    let (vehicle, per_point) = figure_quantities(figures);
    let drawn = (vehicle.len() + per_point.len() * points) as f64;
    if drawn == 0.0 {
        return 0.0;
    }
    let thinned = 2.0 * 2.0 * MIN_BUCKETS as f64 * (2.0 + 2.0 * drawn) + OPEN_ROWS as f64;
    rows.min((EXACT_ROWS as f64).max(thinned)) * drawn
}

/// The quantities a figure set draws: vehicle-wide ones and per-point ones (the columns of
/// every point with them are kept).
pub fn figure_quantities(figures: Figures) -> (Vec<Quantity>, Vec<Quantity>) {
    use Quantity::*;
    match figures {
        Figures::None => (Vec::new(), Vec::new()),
        // A tree's joint coordinates and its carriage's vertical acceleration too, where the
        // run records them (`plot::multibody_figures`).
        // With either set, on flexible spans, the rails' deflections
        // (`plot::rail_deflection_figures`), and the track position a line's figure draws
        // (`plot::line_figures`).
        Figures::StraightRide => (
            vec![Time, Acceleration, Speed, VerticalAcceleration, TrackPosition],
            vec![
                AirGap,
                CurrentLinkage,
                Voltage,
                LiftForce,
                JointCoordinate,
                RailDeflection,
                RailLateralDeflection,
            ],
        ),
        Figures::CurveRide => (
            vec![Time, X, Y, Gamma, MassCentreX, MassCentreY, VerticalAcceleration, TrackPosition],
            vec![
                AirGap,
                LateralOffset,
                CurrentLinkage,
                Voltage,
                LiftForce,
                PointX,
                PointY,
                JointCoordinate,
                RailDeflection,
                RailLateralDeflection,
            ],
        ),
    }
}

/// Rows, each with its number in the run: `values` holds `width` values per row.
#[derive(Debug, Clone, Default)]
struct Rows {
    width: usize,
    seq: Vec<u64>,
    values: Vec<f64>,
}

impl Rows {
    fn new(width: usize) -> Rows {
        Rows { width, seq: Vec::new(), values: Vec::new() }
    }

    fn len(&self) -> usize {
        self.seq.len()
    }

    fn row(&self, i: usize) -> &[f64] {
        &self.values[i * self.width..(i + 1) * self.width]
    }

    fn push(&mut self, seq: u64, row: &[f64]) {
        self.seq.push(seq);
        self.values.extend_from_slice(row);
    }

    fn append(&mut self, other: &Rows) {
        self.seq.extend_from_slice(&other.seq);
        self.values.extend_from_slice(&other.values);
    }

    /// The first and the last row, and of every column but the first (time) the first row
    /// with its smallest and with its largest value (not-a-number left out) and the first row
    /// where it is not finite; in their order.
    fn thinned(&self) -> Rows {
        let n = self.len();
        if n <= 2 {
            return self.clone();
        }
        let mut keep = vec![0, n - 1];
        for j in 1..self.width {
            let (mut lo, mut hi, mut broken): (Option<usize>, Option<usize>, Option<usize>) =
                (None, None, None);
            for i in 0..n {
                let v = self.values[i * self.width + j];
                if !v.is_finite() && broken.is_none() {
                    broken = Some(i);
                }
                if v.is_nan() {
                    continue;
                }
                if lo.is_none_or(|k| v < self.values[k * self.width + j]) {
                    lo = Some(i);
                }
                if hi.is_none_or(|k| v > self.values[k * self.width + j]) {
                    hi = Some(i);
                }
            }
            keep.extend([lo, hi, broken].into_iter().flatten());
        }
        keep.sort_unstable();
        keep.dedup();
        let mut out = Rows::new(self.width);
        for i in keep {
            out.push(self.seq[i], self.row(i));
        }
        out
    }
}

/// The rows of one stretch of time: all of them up to [`EXACT_ROWS`], then thinned by time
/// buckets. The first value of a row is its time.
#[derive(Debug, Clone)]
struct Thinner {
    /// Every row so far, while there are at most [`EXACT_ROWS`].
    exact: Option<Rows>,
    /// Start and width of the buckets \[s\].
    t0: f64,
    bucket: f64,
    /// The thinned rows of the buckets behind, with their bucket numbers.
    closed: Vec<(u64, Rows)>,
    /// The bucket being filled.
    open: (u64, Rows),
}

impl Thinner {
    fn new(width: usize) -> Thinner {
        Thinner {
            exact: Some(Rows::new(width)),
            t0: 0.0,
            bucket: 1.0,
            closed: Vec::new(),
            open: (0, Rows::new(width)),
        }
    }

    fn push(&mut self, seq: u64, row: &[f64]) {
        if let Some(exact) = &mut self.exact {
            exact.push(seq, row);
            if exact.len() > EXACT_ROWS {
                let exact = self.exact.take().unwrap_or_default();
                let t0 = exact.row(0)[0];
                let span = exact.row(exact.len() - 1)[0] - t0;
                let bucket = span / MIN_BUCKETS as f64;
                self.t0 = if t0.is_finite() { t0 } else { 0.0 };
                self.bucket = if bucket > 0.0 && bucket.is_finite() { bucket } else { 1.0 };
                for i in 0..exact.len() {
                    self.push_thinned(exact.seq[i], exact.row(i));
                }
            }
            return;
        }
        self.push_thinned(seq, row);
    }

    fn push_thinned(&mut self, seq: u64, row: &[f64]) {
        let at = ((row[0] - self.t0) / self.bucket).floor();
        // Out of order or not a number: into the open bucket.
        let index = if at >= 0.0 { (at as u64).max(self.open.0) } else { self.open.0 };
        if index != self.open.0 {
            let width = self.open.1.width;
            let (done, rows) = std::mem::replace(&mut self.open, (index, Rows::new(width)));
            if rows.len() > 0 {
                self.closed.push((done, rows.thinned()));
            }
            while self.open.0 >= 2 * MIN_BUCKETS as u64 {
                self.halve();
            }
        }
        self.open.1.push(seq, row);
        if self.open.1.len() >= OPEN_ROWS {
            self.open.1 = self.open.1.thinned();
        }
    }

    /// Doubles the bucket width: neighbouring buckets merge, and their rows are thinned again.
    fn halve(&mut self) {
        self.bucket *= 2.0;
        let mut merged: Vec<(u64, Rows)> = Vec::with_capacity(self.closed.len() / 2 + 1);
        for (index, rows) in std::mem::take(&mut self.closed) {
            let index = index / 2;
            match merged.last_mut() {
                Some((last, into)) if *last == index => {
                    into.append(&rows);
                    *into = into.thinned();
                }
                _ => merged.push((index, rows)),
            }
        }
        self.open.0 /= 2;
        if merged.last().is_some_and(|(last, _)| *last == self.open.0) {
            if let Some((_, mut rows)) = merged.pop() {
                rows.append(&self.open.1);
                self.open.1 = rows;
            }
        }
        self.closed = merged;
    }

    /// The most rows it holds, whatever their number: every row up to [`EXACT_ROWS`], or
    /// fewer than 2 [`MIN_BUCKETS`] closed buckets of at most 2 + 3 (width - 1) rows each and
    /// an open one of at most [`OPEN_ROWS`].
    fn max_len(&self) -> usize {
        let per_bucket = 2 + 3 * self.open.1.width.saturating_sub(1);
        (EXACT_ROWS + 1).max((2 * MIN_BUCKETS - 1) * per_bucket + OPEN_ROWS)
    }

    /// Rows held.
    fn len(&self) -> usize {
        self.exact.as_ref().map_or(0, Rows::len)
            + self.closed.iter().map(|(_, r)| r.len()).sum::<usize>()
            + self.open.1.len()
    }

    /// The kept rows, in order.
    fn into_rows(self) -> Rows {
        if let Some(exact) = self.exact {
            return exact;
        }
        let mut out = Rows::new(self.open.1.width);
        for (_, rows) in &self.closed {
            out.append(rows);
        }
        out.append(&self.open.1.thinned());
        out
    }
}

/// A stretch of time that a figure shows alone (a zoom), thinned on its own; with the last row
/// before it and the first after it.
#[derive(Debug, Clone)]
struct Window {
    from: f64,
    to: f64,
    rows: Thinner,
    before: Option<(u64, Vec<f64>)>,
    after: Option<(u64, Vec<f64>)>,
}

/// The columns of a figure set and a bounded choice of their rows (see the module
/// documentation), fed row by row.
#[derive(Debug, Clone)]
pub struct FigureRecord {
    /// Indices of the kept columns in a full row; time first.
    keep: Vec<usize>,
    columns: Vec<Column>,
    points: Vec<RecordedPoint>,
    has_time: bool,
    whole: Thinner,
    windows: Vec<Window>,
    seq: u64,
    row: Vec<f64>,
}

impl FigureRecord {
    /// A record of the columns (of these points) that `figures` draws, with the straight ride's
    /// zoom window (`StraightRideOptions::default`) thinned on its own.
    pub fn new(figures: Figures, columns: &[Column], points: &[RecordedPoint]) -> FigureRecord {
        let (vehicle, per_point) = figure_quantities(figures);
        // No figures: not even the time.
        let time = columns
            .iter()
            .position(|c| *c == Column::Vehicle(Quantity::Time))
            .filter(|_| vehicle.contains(&Quantity::Time));
        let wanted = |c: &Column| match c {
            Column::Vehicle(q) => vehicle.contains(q),
            Column::Point { quantity, .. } => per_point.contains(quantity),
            Column::Other(_) => false,
        };
        let mut keep: Vec<usize> = time.into_iter().collect();
        keep.extend((0..columns.len()).filter(|&j| Some(j) != time && wanted(&columns[j])));
        let width = keep.len();
        let windows = match (figures, time) {
            (Figures::StraightRide, Some(_)) => {
                let (from, to) = StraightRideOptions::default().zoom_window;
                vec![Window {
                    from: from.min(to),
                    to: from.max(to),
                    rows: Thinner::new(width),
                    before: None,
                    after: None,
                }]
            }
            _ => Vec::new(),
        };
        FigureRecord {
            columns: keep.iter().map(|&j| columns[j].clone()).collect(),
            keep,
            points: points.to_vec(),
            has_time: time.is_some(),
            whole: Thinner::new(width),
            windows,
            seq: 0,
            row: Vec::with_capacity(width),
        }
    }

    /// Takes the next row of the run (one value per column of [`FigureRecord::new`]).
    pub fn push(&mut self, full: &[f64]) {
        if !self.has_time {
            return;
        }
        self.row.clear();
        self.row.extend(self.keep.iter().map(|&j| full.get(j).copied().unwrap_or(f64::NAN)));
        let (seq, row, t) = (self.seq, &self.row, self.row[0]);
        self.whole.push(seq, row);
        for w in &mut self.windows {
            if t < w.from {
                let kept = w.before.get_or_insert_with(|| (seq, Vec::new()));
                kept.0 = seq;
                kept.1.clone_from(row);
            } else if t <= w.to {
                w.rows.push(seq, row);
            } else if w.after.is_none() {
                w.after = Some((seq, row.clone()));
            }
        }
        self.seq += 1;
    }

    /// Rows held now (for the whole run and the windows; a row may count twice).
    pub fn len(&self) -> usize {
        self.whole.len() + self.windows.iter().map(|w| w.rows.len() + 2).sum::<usize>()
    }

    /// The most rows it ever holds ([`FigureRecord::len`]), however many it is fed: a bound
    /// set by the number of kept columns alone.
    pub fn max_len(&self) -> usize {
        self.whole.max_len() + self.windows.iter().map(|w| w.rows.max_len() + 2).sum::<usize>()
    }

    /// True if no row is held.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The kept rows as a time series of the kept columns (every row of the run, if there
    /// were at most [`EXACT_ROWS`]), in the order of the run.
    pub fn into_table(self) -> TimeSeries {
        let width = self.keep.len();
        let mut all = self.whole.into_rows();
        for w in self.windows {
            all.append(&w.rows.into_rows());
            for (seq, row) in w.before.into_iter().chain(w.after) {
                all.push(seq, &row);
            }
        }
        let mut order: Vec<usize> = (0..all.len()).collect();
        order.sort_by_key(|&i| all.seq[i]);
        order.dedup_by_key(|i| all.seq[*i]);
        let mut table = TimeSeries::with_schema(self.columns, self.points, order.len());
        for i in order {
            table.push_row(&all.values[i * width..(i + 1) * width]);
        }
        table
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn schema() -> (Vec<Column>, Vec<RecordedPoint>) {
        let points = vec![RecordedPoint { name: "m".into(), body_position: [0.5, 0.5, 0.0] }];
        let columns = vec![
            Column::Vehicle(Quantity::Time),
            Column::Vehicle(Quantity::X),
            Column::Vehicle(Quantity::Acceleration),
            Column::Point { quantity: Quantity::AirGap, point: 0 },
            Column::Point { quantity: Quantity::GuidanceForce, point: 0 },
        ];
        (columns, points)
    }

    /// A noisy signal with one spike, at 1 kHz.
    fn row(i: usize) -> [f64; 5] {
        let t = i as f64 * 1e-3;
        let noise =
            ((i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11) as f64 / (1u64 << 53) as f64;
        let spike = if i == 123_457 { 5.0 } else { 0.0 };
        [t, t, (3.0 * t).sin() + 0.01 * noise + spike, 2.5e-3 + 1e-5 * noise, 1.0]
    }

    #[test]
    fn the_memory_bound_holds_for_a_long_run_and_refuses_thousands_of_heads() {
        // The conveyor's straight-ride figures draw at most 5 + 7 x 4 columns (a bound: of
        // the 7 per point, a magnet has no joint coordinate, nor rail deflections on rigid
        // rails).
        let bound = figure_memory_bound(Figures::StraightRide, 3.6e6, 4);
        assert_eq!(bound, (2048.0 * 68.0 + 4096.0) * 33.0);
        assert_eq!(bound, figure_memory_bound(Figures::StraightRide, 3.6e9, 4));
        assert_eq!(figure_memory_bound(Figures::StraightRide, 1000.0, 4), 1000.0 * 33.0);
        assert_eq!(figure_memory_bound(Figures::None, 3.6e6, 4), 0.0);
        assert!(figure_memory_bound(Figures::StraightRide, 1001.0, 20_000) > MAX_FIGURE_VALUES);
    }

    #[test]
    fn a_short_run_keeps_every_row_of_the_drawn_columns() {
        let (columns, points) = schema();
        let mut record = FigureRecord::new(Figures::StraightRide, &columns, &points);
        for i in 0..5001 {
            record.push(&row(i));
        }
        let table = record.into_table();
        assert_eq!(table.names(), ["time", "acceleration", "air_gap.m"]);
        assert_eq!(table.len(), 5001);
        for (i, r) in table.rows().enumerate() {
            let full = row(i);
            assert_eq!(r, [full[0], full[2], full[3]]);
        }
    }

    /// Counting, not timing: the rows held stay below a bound that does not depend on the
    /// length of the run, and the extremes of every column survive.
    #[test]
    fn a_long_run_keeps_a_bounded_number_of_rows_and_its_extremes() {
        let (columns, points) = schema();
        // First and last row and per drawn column (acceleration, air gap) the lowest and the
        // highest, per bucket.
        let per_bucket = 2 + 2 * 2;
        let mut record = FigureRecord::new(Figures::StraightRide, &columns, &points);
        let bound = record.max_len();
        assert!(bound < 100_000, "{bound}");
        let n = 1_000_000;
        let mut most = 0;
        for i in 0..n {
            record.push(&row(i));
            most = most.max(record.len());
        }
        assert!(most <= bound, "{most} rows held, more than {bound}");
        // Within what `maglev run` checks before it starts (3 drawn columns of one head).
        assert!((most * 3) as f64 <= figure_memory_bound(Figures::StraightRide, n as f64, 1));
        let table = record.into_table();
        assert!(table.len() < 2 * MIN_BUCKETS * per_bucket + 4000, "{}", table.len());
        let time = table.column("time").unwrap();
        assert!(time.windows(2).all(|w| w[0] < w[1]), "rows in order, each once");
        assert_eq!(time.first(), Some(&0.0));
        assert_eq!(time.last(), Some(&row(n - 1)[0]));
        // Every row of the zoom window (2 s to 4.5 s) and the one on either side.
        let zoom = time.iter().filter(|&&t| (2.0..=4.5).contains(&t)).count();
        assert_eq!(zoom, 2501);
        let all: Vec<[f64; 5]> = (0..n).map(row).collect();
        for (name, j) in [("acceleration", 2), ("air_gap.m", 3)] {
            let kept = table.column(name).unwrap();
            let max = all.iter().map(|r| r[j]).fold(f64::NEG_INFINITY, f64::max);
            let min = all.iter().map(|r| r[j]).fold(f64::INFINITY, f64::min);
            assert!(kept.contains(&max) && kept.contains(&min), "{name}");
        }
        assert!(table.column("acceleration").unwrap().iter().any(|&a| a > 4.0), "the spike");
    }

    #[test]
    fn a_value_that_is_not_a_number_is_kept_where_the_line_breaks() {
        let (columns, points) = schema();
        let mut record = FigureRecord::new(Figures::StraightRide, &columns, &points);
        for i in 0..100_000 {
            let mut r = row(i);
            if i == 77_777 {
                r[3] = f64::NAN;
            }
            record.push(&r);
        }
        let table = record.into_table();
        let gap = table.column("air_gap.m").unwrap();
        assert_eq!(gap.iter().filter(|g| g.is_nan()).count(), 1);
    }

    #[test]
    fn no_figures_keep_nothing_and_no_time_column_keeps_no_rows() {
        let (columns, points) = schema();
        let mut none = FigureRecord::new(Figures::None, &columns, &points);
        none.push(&row(0));
        assert_eq!(none.into_table().width(), 0);
        let mut timeless = FigureRecord::new(Figures::StraightRide, &columns[1..], &points);
        timeless.push(&row(0)[1..]);
        assert!(timeless.is_empty());
        assert!(timeless.into_table().is_empty());
    }
}
