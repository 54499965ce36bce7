//! A recorded time series: typed columns of numbers, one row per output instant. What a run
//! produces, what the CSV holds and what the figures are drawn from.

use std::collections::{HashMap, HashSet};
use std::io;
use std::path::Path;

use crate::columns::{Column, Quantity, RecordedPoint};
use crate::RunOutput;

/// A run's time series, row-major, as `maglev run` writes them to CSV: [`TimeSeries::columns`]
/// says what each column holds ([`Column`]: a [`Quantity`] and, for per-point quantities, the
/// point), `row(i)[j]` is the value of column j at output step i, in SI units. Every row has one
/// value per column: a row given shorter is padded with NaN. If a name occurs twice, the first
/// column counts.
///
/// The values are kept in one vector, row after row: a 5 s ride recorded at 1 kHz is 5 001
/// rows of some 70 values, one allocation rather than one per row (which also lets repeated
/// runs in one process reuse the memory instead of faulting in fresh pages each time).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TimeSeries {
    columns: Vec<Column>,
    points: Vec<RecordedPoint>,
    /// The values, `columns.len()` per row, row after row.
    values: Vec<f64>,
    /// Where [`TimeSeries::series`] finds a column.
    lookup: Lookup,
}

/// The column of each quantity (of each point) and the point of each name, the first where one
/// occurs twice: [`TimeSeries::series`] in constant time, where a search through the columns
/// made the summary and the violations of a vehicle of thousands of heads quadratic (a
/// geometry of 16 000 heads took seconds, 65 000 minutes).
#[derive(Debug, Clone, PartialEq, Default)]
struct Lookup {
    columns: HashMap<(Quantity, Option<usize>), usize>,
    points: HashMap<String, usize>,
}

impl Lookup {
    fn new(columns: &[Column], points: &[RecordedPoint]) -> Lookup {
        let mut lookup = Lookup::default();
        for (k, p) in points.iter().enumerate() {
            lookup.points.entry(p.name.clone()).or_insert(k);
        }
        for (j, c) in columns.iter().enumerate() {
            let key = match c {
                Column::Vehicle(q) => (*q, None),
                // Keyed by the first point of its name, since `series` asks by name.
                Column::Point { quantity, point } => {
                    (*quantity, Some(lookup.points[&points[*point].name]))
                }
                Column::Other(_) => continue,
            };
            lookup.columns.entry(key).or_insert(j);
        }
        lookup
    }
}

impl TimeSeries {
    /// An empty table with columns read from header names, as a CSV file's header is read
    /// ([`Column::parse`]; the points' body positions are unknown).
    pub fn new(names: Vec<String>) -> TimeSeries {
        let mut points = Vec::new();
        let columns: Vec<Column> = names.iter().map(|n| Column::parse(n, &mut points)).collect();
        let lookup = Lookup::new(&columns, &points);
        TimeSeries { columns, points, values: Vec::new(), lookup }
    }

    /// An empty table with these columns of these points and room for `rows` rows.
    pub fn with_schema(
        columns: Vec<Column>,
        points: Vec<RecordedPoint>,
        rows: usize,
    ) -> TimeSeries {
        let values = Vec::with_capacity(rows * columns.len());
        let lookup = Lookup::new(&columns, &points);
        TimeSeries { columns, points, values, lookup }
    }

    /// What each column holds.
    pub fn columns(&self) -> &[Column] {
        &self.columns
    }

    /// The points that per-point columns refer to.
    pub fn points(&self) -> &[RecordedPoint] {
        &self.points
    }

    /// Gives the recorded points the body positions of the geometry's points of the same name
    /// (for a table read back from CSV, whose header names the points but not where they sit).
    pub fn place_points(&mut self, geometry_points: &[maglev_geometry::Point]) {
        for recorded in &mut self.points {
            if let Some(p) = geometry_points.iter().find(|p| p.name == recorded.name) {
                recorded.body_position = p.position;
            }
        }
    }

    /// The header names, `QUANTITY` or `QUANTITY.POINT`, in column order.
    pub fn names(&self) -> Vec<String> {
        self.columns.iter().map(|c| c.name(&self.points)).collect()
    }

    /// Values per row (the number of columns).
    pub fn width(&self) -> usize {
        self.columns.len()
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.values.len().checked_div(self.width()).unwrap_or(0)
    }

    /// True if there are no rows.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Row `i` (panics if there is none).
    pub fn row(&self, i: usize) -> &[f64] {
        let w = self.width();
        &self.values[i * w..(i + 1) * w]
    }

    /// The last row, if any.
    pub fn last_row(&self) -> Option<&[f64]> {
        self.len().checked_sub(1).map(|i| self.row(i))
    }

    /// The rows in order.
    pub fn rows(&self) -> impl ExactSizeIterator<Item = &[f64]> + '_ {
        self.values.chunks_exact(self.width().max(1))
    }

    /// Appends a row; missing values at its end are NaN. Panics if `row` has more values than
    /// there are columns (a programming error: the columns are fixed when the table is made).
    pub fn push_row(&mut self, row: &[f64]) {
        let w = self.width();
        assert!(row.len() <= w, "a row of {} values for {w} columns", row.len());
        self.values.extend_from_slice(row);
        self.values.resize(self.values.len() + (w - row.len()), f64::NAN);
    }

    /// Index of the first column called `name` (`air_gap.magnet_front_left`).
    fn index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c.name(&self.points) == name)
    }

    /// The values of `quantity` (of the point called `point`, for a per-point quantity), one
    /// per row.
    pub fn series(&self, quantity: Quantity, point: Option<&str>) -> Option<Vec<f64>> {
        let point = match point {
            Some(name) => Some(*self.lookup.points.get(name)?),
            None => None,
        };
        let j = *self.lookup.columns.get(&(quantity, point))?;
        Some(self.rows().map(|r| r[j]).collect())
    }

    /// The names of the points with a column of `quantity`, in column order.
    pub fn points_with(&self, quantity: Quantity) -> Vec<String> {
        let mut names: Vec<String> = Vec::new();
        let mut seen = HashSet::new();
        for c in &self.columns {
            if let Column::Point { quantity: q, point } = c {
                let name = &self.points[*point].name;
                if *q == quantity && seen.insert(name) {
                    names.push(name.clone());
                }
            }
        }
        names
    }

    /// The values of the column whose header is `name`, one per row: for a quick look or a
    /// table read back from CSV. Code that knows what it wants asks [`TimeSeries::series`].
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.index(name)?;
        Some(self.rows().map(|r| r[j]).collect())
    }

    /// Parses CSV text (read by the `csv` crate, RFC 4180): a header row of names, then rows
    /// of numbers. Any field may be quoted (the quote opens the field; a comma inside quotes
    /// belongs to it; a header name also after blanks) and blanks around fields are ignored; an empty cell, `nan` or `NaN` is NaN, and so is a
    /// missing cell at the end of a short row. Blank lines are skipped. Errors (kind
    /// `InvalidData`) name the line and the column, or the line of a row longer than the
    /// header.
    pub fn parse_csv(text: &str) -> io::Result<TimeSeries> {
        let bad = |msg: String| io::Error::new(io::ErrorKind::InvalidData, msg);
        let line_of = |p: Option<&csv::Position>| p.map_or(0, csv::Position::line);
        let not_csv =
            |e: csv::Error| bad(format!("CSV line {}: not valid CSV: {e}", line_of(e.position())));
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let mut records = reader.records().filter(|r| match r {
            Ok(rec) => !rec.iter().all(str::is_empty),
            Err(_) => true,
        });
        let Some(header) = records.next() else {
            return Err(bad("CSV: no header row".to_string()));
        };
        // A name quoted after a blank (`time, "x"`) is not a quoted field to RFC 4180, but was
        // always read as one here.
        let unquote = |s: &str| {
            let inner = s.strip_prefix('"').and_then(|s| s.strip_suffix('"'));
            inner.map_or(s, str::trim).to_string()
        };
        let columns: Vec<String> = header.map_err(not_csv)?.iter().map(unquote).collect();
        let mut table = TimeSeries::new(columns);
        let names = table.names();
        let mut row = Vec::with_capacity(table.width());
        for record in records {
            let record = record.map_err(not_csv)?;
            let line = line_of(record.position());
            if record.len() > table.width() {
                return Err(bad(format!(
                    "CSV line {line}: more than the header's {} values (found {})",
                    table.width(),
                    record.len()
                )));
            }
            row.clear();
            for (cell, col) in record.iter().zip(&names) {
                let v = if cell.is_empty() || cell.eq_ignore_ascii_case("nan") {
                    f64::NAN
                } else {
                    cell.parse::<f64>().map_err(|_| {
                        bad(format!("CSV line {line}: column {col}: not a number: {cell:?}"))
                    })?
                };
                row.push(v);
            }
            table.push_row(&row);
        }
        Ok(table)
    }

    /// Reads a CSV file (see [`TimeSeries::parse_csv`]).
    pub fn read_csv(path: &Path) -> io::Result<TimeSeries> {
        let text = std::fs::read_to_string(path)?;
        TimeSeries::parse_csv(&text)
            .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", path.display())))
    }

    /// Names of the support magnets (the points with an air gap column), front to rear and
    /// left to right by their body positions; in column order where a position is unknown.
    pub fn magnets(&self) -> Vec<String> {
        let mut names = self.points_with(Quantity::AirGap);
        let position = |name: &String| {
            self.points.iter().find(|p| &p.name == name).map_or([f64::NAN; 3], |p| p.body_position)
        };
        if names.iter().all(|n| position(n).iter().all(|x| x.is_finite())) {
            // Stable: column order among heads at the same place.
            names.sort_by(|a, b| {
                let (pa, pb) = (position(a), position(b));
                pb[0].total_cmp(&pa[0]).then(pb[1].total_cmp(&pa[1]))
            });
        }
        names
    }
}

/// Where a run's rows go as they are computed ([`Simulation::run`](crate::Simulation::run)): a file
/// written row by row, a [`TimeSeries`] kept in memory, anything that counts or summarises.
pub trait RowSink {
    /// Called once, before the first row: the columns every row has, and the points that
    /// per-point columns refer to.
    fn begin(&mut self, columns: &[Column], points: &[RecordedPoint]) -> io::Result<()>;

    /// The next row: one value per column, in SI units; rows come in time order. An error
    /// stops the run.
    fn push(&mut self, row: &[f64]) -> io::Result<()>;

    /// Called once the run has returned (completed, paused, interrupted or failed), with what
    /// it said; the rows pushed so far are all there will be of this call. By default nothing
    /// happens.
    fn finish(&mut self, output: &RunOutput) -> io::Result<()> {
        let _ = output;
        Ok(())
    }
}

/// Two sinks fed the same rows, in order: `first`, then `second` (a `Tee` of tees feeds
/// more). An error of either stops the run.
#[derive(Debug)]
pub struct Tee<A, B> {
    /// Gets every call first.
    pub first: A,
    /// Gets every call second.
    pub second: B,
}

impl<A: RowSink, B: RowSink> RowSink for Tee<A, B> {
    fn begin(&mut self, columns: &[Column], points: &[RecordedPoint]) -> io::Result<()> {
        self.first.begin(columns, points)?;
        self.second.begin(columns, points)
    }

    fn push(&mut self, row: &[f64]) -> io::Result<()> {
        self.first.push(row)?;
        self.second.push(row)
    }

    fn finish(&mut self, output: &RunOutput) -> io::Result<()> {
        self.first.finish(output)?;
        self.second.finish(output)
    }
}

impl<S: RowSink + ?Sized> RowSink for &mut S {
    fn begin(&mut self, columns: &[Column], points: &[RecordedPoint]) -> io::Result<()> {
        (**self).begin(columns, points)
    }

    fn push(&mut self, row: &[f64]) -> io::Result<()> {
        (**self).push(row)
    }

    fn finish(&mut self, output: &RunOutput) -> io::Result<()> {
        (**self).finish(output)
    }
}

impl RowSink for TimeSeries {
    /// Replaces the table by an empty one with these columns.
    fn begin(&mut self, columns: &[Column], points: &[RecordedPoint]) -> io::Result<()> {
        *self = TimeSeries::with_schema(columns.to_vec(), points.to_vec(), 0);
        Ok(())
    }

    /// Appends the row ([`TimeSeries::push_row`]).
    fn push(&mut self, row: &[f64]) -> io::Result<()> {
        self.push_row(row);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_kept_whole_and_short_ones_padded_with_nan() {
        let mut t = TimeSeries::new(vec!["time".into(), "a".into(), "b".into()]);
        assert!(t.is_empty() && t.last_row().is_none());
        assert_eq!(t.len(), 0);
        t.push_row(&[0.0, 1.0, 2.0]);
        t.push_row(&[1.0]);
        assert_eq!(t.len(), 2);
        assert_eq!(t.row(0), [0.0, 1.0, 2.0]);
        let last = t.last_row().unwrap();
        assert_eq!(last[0], 1.0);
        assert!(last[1].is_nan() && last[2].is_nan());
        assert_eq!(t.rows().map(|r| r[0]).collect::<Vec<_>>(), [0.0, 1.0]);
        assert_eq!(t.column("a").unwrap()[0], 1.0);
        // No columns: no rows either, and no panic.
        assert_eq!(TimeSeries::new(Vec::new()).rows().count(), 0);
    }

    #[test]
    fn magnets_are_ordered_by_their_body_positions_not_their_names() {
        let point = |name: &str, x: f64, y: f64| RecordedPoint {
            name: name.into(),
            body_position: [x, y, 0.0],
        };
        // Names that say nothing of the place; listed rear first.
        let points = vec![point("b", -0.5, 0.3), point("c", 0.5, -0.3), point("a", 0.5, 0.3)];
        let columns = vec![
            Column::Vehicle(Quantity::Time),
            Column::Point { quantity: Quantity::AirGap, point: 0 },
            Column::Point { quantity: Quantity::AirGap, point: 1 },
            Column::Point { quantity: Quantity::AirGap, point: 2 },
            Column::Point { quantity: Quantity::Voltage, point: 2 },
        ];
        let mut t = TimeSeries::with_schema(columns, points, 1);
        t.push_row(&[0.0, 1.0, 2.0, 3.0, 4.0]);
        assert_eq!(t.magnets(), ["a", "c", "b"]); // front left, front right, rear
        assert_eq!(t.points_with(Quantity::Voltage), ["a"]);
        assert_eq!(t.series(Quantity::AirGap, Some("c")), Some(vec![2.0]));
        assert_eq!(t.series(Quantity::Voltage, Some("b")), None);
        assert_eq!(t.series(Quantity::Time, None), Some(vec![0.0]));
        assert_eq!(t.names(), ["time", "air_gap.b", "air_gap.c", "air_gap.a", "voltage.a"]);
        // Read back from names, positions are unknown: column order stays, until the points
        // are placed.
        let mut read_back = TimeSeries::new(t.names());
        assert_eq!(read_back.magnets(), ["b", "c", "a"]);
        let geometry_point = |name: &str, position| maglev_geometry::Point {
            name: name.into(),
            kind: maglev_geometry::PointKind::SupportMagnet,
            position,
        };
        read_back.place_points(&[
            geometry_point("a", [0.5, 0.3, 0.0]),
            geometry_point("b", [-0.5, 0.3, 0.0]),
            geometry_point("c", [0.5, -0.3, 0.0]),
        ]);
        assert_eq!(read_back.magnets(), ["a", "c", "b"]);
    }

    #[test]
    fn csv_with_quoted_fields_blank_lines_and_short_rows() {
        let text = "\"time\",\"air_gap.front,left\" , \"x\"\n\n0,\"1.5e-3\", 2\r\n  \n1,,nan\n2\n";
        let t = TimeSeries::parse_csv(text).unwrap();
        assert_eq!(t.names(), ["time", "air_gap.front,left", "x"]);
        assert_eq!(t.len(), 3);
        assert_eq!(t.row(0), [0.0, 1.5e-3, 2.0]);
        assert!(t.row(1)[1].is_nan() && t.row(1)[2].is_nan());
        assert_eq!(t.row(2)[0], 2.0);
        assert!(t.row(2)[1].is_nan());
    }

    #[test]
    fn csv_errors_name_file_line_and_column() {
        let err = |text: &str| TimeSeries::parse_csv(text).unwrap_err().to_string();
        // Line 4 of the file (the blank line 2 counts); a quoted comma stays in its cell.
        let e = err("time,a,b\n\n0,1,2\n1,\"2,5\",3\n");
        assert_eq!(e, "CSV line 4: column a: not a number: \"2,5\"");
        let e = err("time,a\n0,1\n1,2,3\n");
        assert_eq!(e, "CSV line 3: more than the header's 2 values (found 3)");
        assert_eq!(err("\n \n"), "CSV: no header row");
        let path = std::env::temp_dir().join(format!("maglev-ts-{}.csv", std::process::id()));
        std::fs::write(&path, "time,a\n0,1\n0.5,x1\n").unwrap();
        let e = TimeSeries::read_csv(&path).unwrap_err();
        std::fs::remove_file(&path).unwrap();
        assert_eq!(e.kind(), io::ErrorKind::InvalidData);
        let expected = format!("{}: CSV line 3: column a: not a number: \"x1\"", path.display());
        assert_eq!(e.to_string(), expected);
    }

    #[test]
    #[should_panic(expected = "a row of 3 values for 2 columns")]
    fn a_row_longer_than_the_columns_panics() {
        TimeSeries::new(vec!["time".into(), "a".into()]).push_row(&[0.0, 1.0, 2.0]);
    }
}
