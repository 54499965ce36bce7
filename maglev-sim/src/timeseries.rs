//! A recorded time series: named columns of numbers, one row per output instant. What a run
//! produces, what the CSV holds and what the figures are drawn from.

use std::io;
use std::path::Path;

/// A run's time series, row-major, as `maglev run` writes them to CSV: `columns` are the
/// header names (conventions.md, "Time series output": `time`, `x`, ..., `air_gap.NAME`, ...),
/// `rows[i][j]` is the value of column j at output step i, in SI units. A row shorter than the
/// header reads as NaN in the missing columns. If a name occurs twice, the first column counts.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TimeSeries {
    /// Column names.
    pub columns: Vec<String>,
    /// Rows of values.
    pub rows: Vec<Vec<f64>>,
}

impl TimeSeries {
    /// An empty table with these columns.
    pub fn new(columns: Vec<String>) -> TimeSeries {
        TimeSeries { columns, rows: Vec::new() }
    }

    /// Appends a row.
    pub fn push_row(&mut self, row: Vec<f64>) {
        self.rows.push(row);
    }

    /// Index of the first column called `name`.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// Whether a column called `name` exists.
    pub fn has(&self, name: &str) -> bool {
        self.index(name).is_some()
    }

    /// The values of column `name`, one per row (NaN where a row is too short).
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.index(name)?;
        Some(self.rows.iter().map(|r| r.get(j).copied().unwrap_or(f64::NAN)).collect())
    }

    /// Parses CSV text: a header row of names, then rows of numbers separated by commas
    /// (surrounding blanks and quotes around names are ignored; an empty cell, `nan` or `NaN` is
    /// NaN). Blank lines are skipped. Errors (kind `InvalidData`) name the line and the cell.
    pub fn parse_csv(text: &str) -> io::Result<TimeSeries> {
        let bad = |msg: String| io::Error::new(io::ErrorKind::InvalidData, msg);
        let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
        let Some((_, header)) = lines.next() else {
            return Err(bad("CSV: no header row".to_string()));
        };
        let columns: Vec<String> =
            header.split(',').map(|c| c.trim().trim_matches('"').to_string()).collect();
        let mut table = TimeSeries::new(columns);
        for (n, line) in lines {
            let mut row = Vec::with_capacity(table.columns.len());
            for (j, cell) in line.split(',').enumerate() {
                let cell = cell.trim();
                let v = if cell.is_empty() || cell.eq_ignore_ascii_case("nan") {
                    f64::NAN
                } else {
                    cell.parse::<f64>().map_err(|_| {
                        let col = table.columns.get(j).map(String::as_str).unwrap_or("?");
                        bad(format!("CSV line {}: column {col}: not a number: {cell:?}", n + 1))
                    })?
                };
                row.push(v);
            }
            table.rows.push(row);
        }
        Ok(table)
    }

    /// Reads a CSV file (see [`TimeSeries::parse_csv`]).
    pub fn read_csv(path: &Path) -> io::Result<TimeSeries> {
        let text = std::fs::read_to_string(path)?;
        TimeSeries::parse_csv(&text)
            .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", path.display())))
    }

    /// Names of the support magnets: NAME of every `air_gap.NAME` column, front before middle
    /// before rear and left before right where the names say so (`front`, `middle`/`centre`,
    /// `rear`, `left`, `right`), otherwise in column order.
    pub fn magnets(&self) -> Vec<String> {
        let mut names: Vec<String> = Vec::new();
        for c in &self.columns {
            if let Some(name) = c.strip_prefix("air_gap.") {
                if !names.iter().any(|n| n == name) {
                    names.push(name.to_string());
                }
            }
        }
        let rank = |n: &String| {
            let fr = if n.contains("front") {
                0
            } else if n.contains("middle") || n.contains("centre") || n.contains("center") {
                1
            } else if n.contains("rear") {
                2
            } else {
                3
            };
            let lr = if n.contains("left") {
                0
            } else if n.contains("right") {
                1
            } else {
                2
            };
            (fr, lr)
        };
        names.sort_by_key(rank); // stable: column order among equals
        names
    }
}
