//! The text of a CSV input file as the project reads it (the magnet's grid, a rail profile):
//! comment lines and lines of blanks skipped, fields trimmed, rows of any length, and every
//! record with its line number in the file.

/// A CSV file's text with its comment lines blanked: lines whose first non-blank character is
/// one of the comment characters become empty lines, which the reader skips, so that the other
/// lines keep their numbers in the file. A spreadsheet's UTF-8 byte-order mark is not part of
/// the first line.
pub(crate) struct CsvText {
    uncommented: String,
}

impl CsvText {
    pub(crate) fn new(text: &str, comment: &[char]) -> CsvText {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let uncommented = text
            .split_inclusive('\n')
            .map(|l| if l.trim_start().starts_with(comment) { "\n" } else { l })
            .collect();
        CsvText { uncommented }
    }

    /// The records with their line numbers (1-based), without the lines of blanks only.
    pub(crate) fn records(
        &self,
    ) -> impl Iterator<Item = Result<(u64, csv::StringRecord), csv::Error>> + '_ {
        let reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(self.uncommented.as_bytes());
        reader.into_records().filter_map(|r| match r {
            Ok(rec) if rec.iter().all(str::is_empty) => None,
            Ok(rec) => Some(Ok((rec.position().map_or(0, |p| p.line()), rec))),
            Err(e) => Some(Err(e)),
        })
    }
}

/// The finite number in the field `text` of column `name` on line `line`, or the field (`line
/// N, column NAME`) and reason of an input error.
pub(crate) fn number(text: &str, line: u64, name: &str) -> Result<f64, (String, String)> {
    let at = || format!("line {line}, column {name}");
    match text.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        // Not echoed: the text is one of the spellings of infinity or NaN.
        Ok(_) => Err((at(), "not a finite number".into())),
        Err(_) => Err((at(), format!("not a number: \"{text}\""))),
    }
}

/// A reader's error as the field (`line N`, where known) and the reason of an input error.
pub(crate) fn csv_error(e: &csv::Error) -> (String, String) {
    let line = e.position().map_or(String::new(), |p| format!("line {}", p.line()));
    (line, format!("not valid CSV: {e}"))
}
