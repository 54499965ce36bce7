//! The results table of a study: one row per run, written as CSV and Parquet, and the journal
//! that a killed study resumes from.

use crate::error::StudyError;
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;
use std::sync::Arc;

use parquet::basic::{LogicalType, Repetition, Type as PhysicalType};
use parquet::data_type::{BoolType, ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;

/// The columns of a study's results: `run`, the parameters (named by their paths), the
/// metrics, then `violations`, `status` and `within_limits`.
#[derive(Debug, Clone, PartialEq)]
pub struct Schema {
    /// The parameters' JSON Pointers.
    pub parameters: Vec<String>,
    /// The metrics' names.
    pub metrics: Vec<String>,
}

/// One run's row.
#[derive(Debug, Clone, PartialEq)]
pub struct ResultRow {
    /// Index in the design.
    pub run: u64,
    /// Parameter values, in the schema's order.
    pub parameters: Vec<f64>,
    /// Metric values (NaN: does not apply), in the schema's order.
    pub metrics: Vec<f64>,
    /// Number of violations.
    pub violations: u64,
    /// `completed`, `violations`, `stopped` or `interrupted`.
    pub status: String,
    /// Whether the run kept the study's limits.
    pub within_limits: bool,
}

impl Schema {
    /// The header of the CSV table.
    pub fn header(&self) -> Vec<String> {
        let mut header = vec!["run".to_string()];
        header.extend(self.parameters.iter().cloned());
        header.extend(self.metrics.iter().cloned());
        header.extend(["violations", "status", "within_limits"].map(String::from));
        header
    }
}

/// A number as the CSV holds it: the shortest text that reads back to the same f64; empty for
/// NaN (a metric that does not apply).
fn number(x: f64) -> String {
    if x.is_nan() {
        String::new()
    } else {
        format!("{x:?}")
    }
}

impl ResultRow {
    /// The row's CSV fields, in the order of [`Schema::header`].
    pub fn fields(&self) -> Vec<String> {
        let mut fields = vec![self.run.to_string()];
        fields.extend(self.parameters.iter().map(|&x| number(x)));
        fields.extend(self.metrics.iter().map(|&x| number(x)));
        fields.push(self.violations.to_string());
        fields.push(self.status.clone());
        fields.push(self.within_limits.to_string());
        fields
    }

    /// Reads a row back from its CSV fields; `None` if they do not fit the schema (a line
    /// cut off when a study was killed).
    pub fn parse(schema: &Schema, fields: &[&str]) -> Option<ResultRow> {
        let (p, m) = (schema.parameters.len(), schema.metrics.len());
        if fields.len() != 1 + p + m + 3 {
            return None;
        }
        let value = |s: &str| if s.is_empty() { Some(f64::NAN) } else { s.parse().ok() };
        let values = |range: std::ops::Range<usize>| -> Option<Vec<f64>> {
            fields[range].iter().map(|s| value(s)).collect()
        };
        let status = fields[1 + p + m + 1];
        if !["completed", "violations", "stopped", "interrupted", "invalid"].contains(&status) {
            return None;
        }
        Some(ResultRow {
            run: fields[0].parse().ok()?,
            parameters: values(1..1 + p)?,
            metrics: values(1 + p..1 + p + m)?,
            violations: fields[1 + p + m].parse().ok()?,
            status: status.to_string(),
            within_limits: fields[1 + p + m + 2].parse().ok()?,
        })
    }
}

/// Writes `rows` (in the order given) as a CSV table with the schema's header.
pub fn write_csv(path: &Path, schema: &Schema, rows: &[ResultRow]) -> io::Result<()> {
    let mut writer = csv::Writer::from_writer(BufWriter::new(File::create(path)?));
    writer.write_record(schema.header())?;
    for row in rows {
        writer.write_record(row.fields())?;
    }
    writer.flush()?;
    writer.into_inner().map_err(|e| e.into_error())?.into_inner()?.sync_all()
}

/// Reads the rows of a CSV table written by [`write_csv`] or a journal. A last row cut off
/// without a line end (a study killed while writing it) is left out; any other row that does
/// not fit the schema, and a header that is not the schema's, is an error naming the line.
pub fn read_csv(path: &Path, schema: &Schema) -> Result<Vec<ResultRow>, StudyError> {
    read_csv_rows(path, schema).map_err(StudyError::Files)
}

fn read_csv_rows(path: &Path, schema: &Schema) -> Result<Vec<ResultRow>, String> {
    let name = path.display();
    // A journal is read row by row, so its size needs no limit; but a device or a link to one
    // (`/dev/full`, `/dev/zero`) would be read for ever into one endless row.
    let metadata = std::fs::metadata(path).map_err(|e| format!("{name}: {e}"))?;
    if !metadata.is_file() {
        return Err(format!("{name}: not a regular file (a directory, a device or a pipe)"));
    }
    let mut reader = csv::ReaderBuilder::new()
        .flexible(true)
        .from_path(path)
        .map_err(|e| format!("{name}: {e}"))?;
    let header: Vec<String> =
        reader.headers().map_err(|e| format!("{name}: {e}"))?.iter().map(String::from).collect();
    if header != schema.header() {
        return Err(format!("{name}: its columns are not those of this study"));
    }
    // A row that does not read is refused, naming its line, unless it is the last and cut off
    // (no line end): a study killed while it wrote the row; its run is simply run again.
    let mut rows = Vec::new();
    let mut unread: Option<(u64, String)> = None;
    for record in reader.records() {
        if let Some((line, why)) = unread.take() {
            return Err(format!("{name}: line {line}: {why}"));
        }
        match record {
            Ok(record) => {
                let fields: Vec<&str> = record.iter().collect();
                match ResultRow::parse(schema, &fields) {
                    Some(row) => rows.push(row),
                    None => {
                        let line = record.position().map_or(0, |p| p.line());
                        unread = Some((line, "not a row of this study's columns".to_string()));
                    }
                }
            }
            Err(e) => {
                let line = e.position().map_or(0, |p| p.line());
                unread = Some((line, e.to_string()));
            }
        }
    }
    if let Some((line, why)) = unread {
        if ends_with_line_end(path).map_err(|e| format!("{name}: {e}"))? {
            return Err(format!("{name}: line {line}: {why}"));
        }
    }
    Ok(rows)
}

/// Appends rows to a CSV journal, each flushed to the file as soon as it is written.
fn ends_with_line_end(path: &Path) -> io::Result<bool> {
    use std::io::{Read, Seek, SeekFrom};
    let mut file = File::open(path)?;
    if file.seek(SeekFrom::End(0))? == 0 {
        return Ok(true);
    }
    file.seek(SeekFrom::End(-1))?;
    let mut last = [0u8];
    file.read_exact(&mut last)?;
    Ok(last[0] == b'\n')
}

pub struct Journal {
    file: BufWriter<File>,
}

impl Journal {
    /// Starts `path` afresh with `rows` (those kept from an earlier attempt), then appends.
    pub fn create(path: &Path, schema: &Schema, rows: &[ResultRow]) -> io::Result<Journal> {
        let partial = path.with_extension("csv.partial");
        write_csv(&partial, schema, rows)?;
        std::fs::rename(&partial, path)?;
        let file = std::fs::OpenOptions::new().append(true).open(path)?;
        Ok(Journal { file: BufWriter::new(file) })
    }

    /// Appends one row and flushes it.
    pub fn append(&mut self, row: &ResultRow) -> io::Result<()> {
        let mut line = csv::Writer::from_writer(Vec::new());
        line.write_record(row.fields())?;
        let bytes = line.into_inner().map_err(|e| e.into_error())?;
        self.file.write_all(&bytes)?;
        self.file.flush()
    }
}

/// Writes the rows as a Parquet file: `run` and `violations` as INT64, the parameters and
/// metrics as DOUBLE (a metric that does not apply is null), `status` as a UTF-8 string and
/// `within_limits` as BOOLEAN.
pub fn write_parquet(path: &Path, schema: &Schema, rows: &[ResultRow]) -> Result<(), StudyError> {
    write_parquet_file(path, schema, rows)
        .map_err(|e| StudyError::Files(format!("{}: {e}", path.display())))
}

fn write_parquet_file(
    path: &Path,
    schema: &Schema,
    rows: &[ResultRow],
) -> parquet::errors::Result<()> {
    let column = |name: &str, physical, repetition, logical| {
        Type::primitive_type_builder(name, physical)
            .with_repetition(repetition)
            .with_logical_type(logical)
            .build()
            .map(Arc::new)
    };
    let mut fields = vec![column("run", PhysicalType::INT64, Repetition::REQUIRED, None)?];
    for name in &schema.parameters {
        fields.push(column(name, PhysicalType::DOUBLE, Repetition::REQUIRED, None)?);
    }
    for name in &schema.metrics {
        fields.push(column(name, PhysicalType::DOUBLE, Repetition::OPTIONAL, None)?);
    }
    fields.push(column("violations", PhysicalType::INT64, Repetition::REQUIRED, None)?);
    let string = Some(LogicalType::String);
    fields.push(column("status", PhysicalType::BYTE_ARRAY, Repetition::REQUIRED, string)?);
    fields.push(column("within_limits", PhysicalType::BOOLEAN, Repetition::REQUIRED, None)?);
    let parquet_schema = Arc::new(Type::group_type_builder("results").with_fields(fields).build()?);
    let properties = Arc::new(
        WriterProperties::builder()
            .set_created_by(format!("maglev {}", env!("CARGO_PKG_VERSION")))
            .build(),
    );
    let file = File::create(path)?;
    let mut writer = SerializedFileWriter::new(file, parquet_schema, properties)?;
    let mut group = writer.next_row_group()?;
    let mut index = 0;
    let (p, m) = (schema.parameters.len(), schema.metrics.len());
    while let Some(mut column) = group.next_column()? {
        match index {
            0 => {
                let runs: Vec<i64> = rows.iter().map(|r| r.run as i64).collect();
                column.typed::<Int64Type>().write_batch(&runs, None, None)?;
            }
            i if i <= p => {
                let values: Vec<f64> = rows.iter().map(|r| r.parameters[i - 1]).collect();
                column.typed::<DoubleType>().write_batch(&values, None, None)?;
            }
            i if i <= p + m => {
                let all = rows.iter().map(|r| r.metrics[i - 1 - p]);
                let values: Vec<f64> = all.clone().filter(|x| !x.is_nan()).collect();
                let defined: Vec<i16> = all.map(|x| i16::from(!x.is_nan())).collect();
                column.typed::<DoubleType>().write_batch(&values, Some(&defined), None)?;
            }
            i if i == p + m + 1 => {
                let counts: Vec<i64> = rows.iter().map(|r| r.violations as i64).collect();
                column.typed::<Int64Type>().write_batch(&counts, None, None)?;
            }
            i if i == p + m + 2 => {
                let status: Vec<ByteArray> =
                    rows.iter().map(|r| ByteArray::from(r.status.as_str())).collect();
                column.typed::<ByteArrayType>().write_batch(&status, None, None)?;
            }
            _ => {
                let within: Vec<bool> = rows.iter().map(|r| r.within_limits).collect();
                column.typed::<BoolType>().write_batch(&within, None, None)?;
            }
        }
        column.close()?;
        index += 1;
    }
    group.close()?;
    writer.close()?;
    Ok(())
}
