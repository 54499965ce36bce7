//! Recorded tables read back for figures: a run's `timeseries.csv` (or any CSV of a header and
//! numbers) and a study's Parquet series (`series/run-NNNNNN.parquet`), column by column and
//! only the columns asked for, so that a long run is read in the time its few columns take.

use std::fs::File;
use std::io;
use std::path::{Path, PathBuf};

use parquet::column::reader::ColumnReader;
use parquet::file::reader::{FileReader, SerializedFileReader};

/// Values read per call from a Parquet column.
const PARQUET_BATCH: usize = 65_536;

/// A recorded table on disk: which file, and in which format.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TableFile {
    /// The file read (`DIR/timeseries.csv` for a run directory DIR).
    pub path: PathBuf,
    /// Parquet, else CSV.
    pub parquet: bool,
}

impl TableFile {
    /// `path` as a table: a run directory (its `timeseries.csv`), a `.parquet` file or a CSV
    /// file. An error (kind `NotFound` or `InvalidInput`) says what was found instead.
    pub fn find(path: &Path) -> io::Result<TableFile> {
        let metadata = std::fs::metadata(path)
            .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", path.display())))?;
        if metadata.is_dir() {
            let csv = path.join("timeseries.csv");
            if csv.is_file() {
                return Ok(TableFile { path: csv, parquet: false });
            }
            let series = path.join("series");
            let hint = if series.is_dir() {
                format!(
                    "; a study's series are files of its own: {} (a line's vehicle's: {})",
                    series.join("run-000000.parquet").display(),
                    series.join("VEHICLE").join("run-000000.parquet").display()
                )
            } else {
                String::new()
            };
            return Err(io::Error::new(
                io::ErrorKind::NotFound,
                format!("{}: a directory without timeseries.csv{hint}", path.display()),
            ));
        }
        if !metadata.is_file() {
            // A FIFO would block the read until someone writes it; a device never ends.
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "{}: not a regular file (a run directory, CSV or Parquet file)",
                    path.display()
                ),
            ));
        }
        let parquet = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("parquet"));
        Ok(TableFile { path: path.to_path_buf(), parquet })
    }

    /// The column names, in file order.
    pub fn names(&self) -> io::Result<Vec<String>> {
        if self.parquet {
            let reader = self.parquet_reader()?;
            let schema = reader.metadata().file_metadata().schema_descr_ptr();
            Ok(schema.columns().iter().map(|c| c.name().to_string()).collect())
        } else {
            let mut reader = self.csv_reader()?;
            let mut header = csv::StringRecord::new();
            let found = reader.read_record(&mut header).map_err(|e| self.bad_csv(&e))?;
            if !found {
                return Err(self.invalid("no header row".to_string()));
            }
            Ok(header.iter().map(unquote).collect())
        }
    }

    /// The values of the columns `wanted` (indices into [`TableFile::names`]), one vector each
    /// in the order asked. A CSV cell that is empty, `nan` or missing at the end of a short row
    /// is NaN; any other cell that is not a number is an error naming its line and column.
    pub fn read(&self, wanted: &[usize]) -> io::Result<Vec<Vec<f64>>> {
        if self.parquet {
            self.read_parquet(wanted)
        } else {
            self.read_csv(wanted)
        }
    }

    fn read_csv(&self, wanted: &[usize]) -> io::Result<Vec<Vec<f64>>> {
        let names = self.names()?;
        let mut reader = self.csv_reader()?;
        let mut columns = vec![Vec::new(); wanted.len()];
        let mut record = csv::ByteRecord::new();
        let mut header = true;
        while reader.read_byte_record(&mut record).map_err(|e| self.bad_csv(&e))? {
            if std::mem::take(&mut header) || record.iter().all(<[u8]>::is_empty) {
                continue;
            }
            for (column, &j) in columns.iter_mut().zip(wanted) {
                let cell = record.get(j).unwrap_or_default();
                let value = if cell.is_empty() || cell.eq_ignore_ascii_case(b"nan") {
                    f64::NAN
                } else {
                    std::str::from_utf8(cell).ok().and_then(|s| s.parse().ok()).ok_or_else(
                        || {
                            let line = record.position().map_or(0, csv::Position::line);
                            self.invalid(format!(
                                "line {line}: column {}: not a number: {:?}",
                                names[j],
                                String::from_utf8_lossy(cell)
                            ))
                        },
                    )?
                };
                column.push(value);
            }
        }
        Ok(columns)
    }

    fn read_parquet(&self, wanted: &[usize]) -> io::Result<Vec<Vec<f64>>> {
        let reader = self.parquet_reader()?;
        let names = self.names()?;
        let schema = reader.metadata().file_metadata().schema_descr_ptr();
        let mut columns = vec![Vec::new(); wanted.len()];
        for group in 0..reader.num_row_groups() {
            let group = reader.get_row_group(group).map_err(|e| self.invalid(e.to_string()))?;
            for (column, &j) in columns.iter_mut().zip(wanted) {
                let failed = |e: parquet::errors::ParquetError| {
                    self.invalid(format!("column {}: {e}", names[j]))
                };
                // An OPTIONAL column (a study's metrics) has a definition level per row: below
                // the largest, the row is null, drawn as a gap (NaN).
                let most = schema.column(j).max_def_level();
                let mut levels = Vec::new();
                let mut values = Vec::new();
                match group.get_column_reader(j).map_err(failed)? {
                    ColumnReader::DoubleColumnReader(mut r) => loop {
                        let (rows, _, _) = r
                            .read_records(
                                PARQUET_BATCH,
                                (most > 0).then_some(&mut levels),
                                None,
                                &mut values,
                            )
                            .map_err(failed)?;
                        if rows == 0 {
                            break;
                        }
                    },
                    ColumnReader::Int64ColumnReader(mut r) => {
                        let mut integers = Vec::new();
                        loop {
                            let (rows, _, _) = r
                                .read_records(
                                    PARQUET_BATCH,
                                    (most > 0).then_some(&mut levels),
                                    None,
                                    &mut integers,
                                )
                                .map_err(failed)?;
                            if rows == 0 {
                                break;
                            }
                        }
                        values.extend(integers.iter().map(|&i| i as f64));
                    }
                    _ => {
                        return Err(self.invalid(format!(
                            "column {}: not a column of numbers (DOUBLE or INT64)",
                            names[j]
                        )))
                    }
                }
                if most == 0 {
                    column.extend(values);
                } else {
                    let mut present = values.into_iter();
                    column.extend(levels.iter().map(|&level| {
                        if level == most {
                            present.next().unwrap_or(f64::NAN)
                        } else {
                            f64::NAN
                        }
                    }));
                }
            }
        }
        Ok(columns)
    }

    fn parquet_reader(&self) -> io::Result<SerializedFileReader<File>> {
        let file = File::open(&self.path)
            .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", self.path.display())))?;
        SerializedFileReader::new(file)
            .map_err(|e| self.invalid(format!("not a Parquet file the reader can read: {e}")))
    }

    fn csv_reader(&self) -> io::Result<csv::Reader<File>> {
        let file = File::open(&self.path)
            .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", self.path.display())))?;
        Ok(csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(file))
    }

    fn bad_csv(&self, e: &csv::Error) -> io::Error {
        let line = e.position().map_or(0, csv::Position::line);
        self.invalid(format!("line {line}: not valid CSV: {e}"))
    }

    fn invalid(&self, reason: String) -> io::Error {
        io::Error::new(io::ErrorKind::InvalidData, format!("{}: {reason}", self.path.display()))
    }
}

/// A header name quoted after a blank (`time, "x"`), as `TimeSeries::parse_csv` reads it.
fn unquote(s: &str) -> String {
    let inner = s.strip_prefix('"').and_then(|s| s.strip_suffix('"'));
    inner.map_or(s, str::trim).to_string()
}
