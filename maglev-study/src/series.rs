//! `--keep-series`: every run's time series as one file of a Parquet dataset (a line's: one
//! dataset per vehicle), rows streamed in row groups so that a long run does not sit in memory.

use std::fs::File;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use maglev_sim::{Column, RecordedPoint, RowSink};
use parquet::basic::{Repetition, Type as PhysicalType};
use parquet::data_type::{DoubleType, Int64Type};
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;

/// Rows per row group.
const GROUP_ROWS: usize = 16_384;

/// Writes one run's rows to `series/run-NNNNNN.parquet` (a line's vehicle's to
/// `series/VEHICLE/run-NNNNNN.parquet`): a column `run`, then the time series'
/// columns under their CSV names (docs/formats.md), all DOUBLE but `run` (INT64).
pub struct SeriesWriter {
    path: PathBuf,
    run: u64,
    writer: Option<SerializedFileWriter<File>>,
    /// Buffered values, column by column.
    columns: Vec<Vec<f64>>,
}

fn to_io(e: parquet::errors::ParquetError) -> io::Error {
    io::Error::other(e)
}

impl SeriesWriter {
    /// A writer of run `run`'s series into the dataset directory `dir`.
    pub fn new(dir: &Path, run: u64) -> SeriesWriter {
        SeriesWriter {
            path: dir.join(format!("run-{run:06}.parquet")),
            run,
            writer: None,
            columns: Vec::new(),
        }
    }

    /// A writer of the rows of vehicle `name` of a line in run `run`, into
    /// `NAME/run-NNNNNN.parquet` of the dataset directory `dir`: each vehicle's files are a
    /// dataset of their own, in its columns (the vehicles of a line need not have the same).
    /// The vehicle's directory is made when its first rows begin.
    pub fn of_vehicle(dir: &Path, run: u64, name: &str) -> SeriesWriter {
        SeriesWriter::new(&dir.join(name), run)
    }

    fn flush_group(&mut self) -> io::Result<()> {
        let rows = self.columns.first().map_or(0, Vec::len);
        let Some(writer) = self.writer.as_mut() else { return Ok(()) };
        if rows == 0 {
            return Ok(());
        }
        let mut group = writer.next_row_group().map_err(to_io)?;
        let runs = vec![self.run as i64; rows];
        let mut index = 0;
        while let Some(mut column) = group.next_column().map_err(to_io)? {
            if index == 0 {
                column.typed::<Int64Type>().write_batch(&runs, None, None).map_err(to_io)?;
            } else {
                let values = &self.columns[index - 1];
                column.typed::<DoubleType>().write_batch(values, None, None).map_err(to_io)?;
            }
            column.close().map_err(to_io)?;
            index += 1;
        }
        group.close().map_err(to_io)?;
        self.columns.iter_mut().for_each(Vec::clear);
        Ok(())
    }

    /// Writes the last rows and closes the file.
    pub fn finish(mut self) -> io::Result<PathBuf> {
        self.flush_group()?;
        if let Some(writer) = self.writer.take() {
            writer.close().map_err(to_io)?;
        }
        Ok(self.path)
    }
}

impl RowSink for SeriesWriter {
    fn begin(&mut self, columns: &[Column], points: &[RecordedPoint]) -> io::Result<()> {
        let mut fields = vec![Arc::new(
            Type::primitive_type_builder("run", PhysicalType::INT64)
                .with_repetition(Repetition::REQUIRED)
                .build()
                .map_err(to_io)?,
        )];
        for c in columns {
            fields.push(Arc::new(
                Type::primitive_type_builder(&c.name(points), PhysicalType::DOUBLE)
                    .with_repetition(Repetition::REQUIRED)
                    .build()
                    .map_err(to_io)?,
            ));
        }
        let schema = Arc::new(
            Type::group_type_builder("series").with_fields(fields).build().map_err(to_io)?,
        );
        let properties = Arc::new(
            WriterProperties::builder()
                .set_created_by(format!("maglev {}", env!("CARGO_PKG_VERSION")))
                .build(),
        );
        if let Some(dir) = self.path.parent() {
            std::fs::create_dir_all(dir)?;
        }
        let file = File::create(&self.path)?;
        self.writer = Some(SerializedFileWriter::new(file, schema, properties).map_err(to_io)?);
        self.columns = vec![Vec::with_capacity(GROUP_ROWS); columns.len()];
        Ok(())
    }

    fn push(&mut self, row: &[f64]) -> io::Result<()> {
        for (column, &value) in self.columns.iter_mut().zip(row) {
            column.push(value);
        }
        if self.columns.first().map_or(0, Vec::len) >= GROUP_ROWS {
            self.flush_group()?;
        }
        Ok(())
    }
}
