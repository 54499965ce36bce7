//! Reading JSON input files into typed structs, with errors that name the file, the line and
//! column, the field and the reason.
//!
//! Every JSON input of the project (geometry, state, scenario, circuit, magnet table) is read
//! in two steps:
//!
//! 1. [`Document::deserialize`]: serde derive into the file's typed struct. Structure and types
//!    are checked here: a missing field, a string where a number belongs, an unknown field (with
//!    a "did you mean" when a known one is close), a duplicate key. `serde_path_to_error` gives
//!    the field path and serde_json the line and column.
//! 2. The type's own checks of the values (a positive mass, an inertia tensor that a body can
//!    have, set points between the stops), reported with [`Field::error`] at the field's path;
//!    the line and column are looked up in the text.
//!
//! Field paths are written the way `jq` would: `points[3].position`.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde_json::Value;

/// An error in an input file: which file, where, which field, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct InputError {
    /// The file the value came from (or a label such as `<string>`).
    pub file: PathBuf,
    /// Path of the offending field, e.g. `points[2].position`; empty for the whole file.
    pub field: String,
    /// What is wrong, in words.
    pub reason: String,
    /// Line (1-based) of the offending value in the file, where known.
    pub line: Option<usize>,
    /// Column (1-based, in characters) of the offending value, where known.
    pub column: Option<usize>,
}

impl InputError {
    /// An error about `field` of `file` (no position).
    pub fn new(file: &Path, field: impl Into<String>, reason: impl Into<String>) -> InputError {
        InputError {
            file: file.to_path_buf(),
            field: field.into(),
            reason: reason.into(),
            line: None,
            column: None,
        }
    }

    /// The same error, placed at `line` and `column` (1-based) of the file.
    pub fn at(mut self, line: usize, column: usize) -> InputError {
        self.line = Some(line);
        self.column = Some(column);
        self
    }

    /// An error about a file that cannot be read at all.
    pub fn unreadable(path: &Path, error: &std::io::Error) -> InputError {
        InputError::new(path, "", format!("cannot read file: {error}"))
    }
}

impl fmt::Display for InputError {
    /// `file:line:column: field `path`: reason`, the way compilers place their messages, so
    /// that editors and terminals can jump to the spot.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        match (self.line, self.column) {
            (Some(line), Some(column)) => write!(f, ":{line}:{column}")?,
            (Some(line), None) => write!(f, ":{line}")?,
            _ => {}
        }
        if self.field.is_empty() {
            write!(f, ": {}", self.reason)
        } else {
            write!(f, ": field `{}`: {}", shorten(&self.field), self.reason)
        }
    }
}

impl std::error::Error for InputError {}

/// A number as messages show it: Rust's shortest form that reads back (`0.0025`, `-60`), or
/// with a precision (`{:.3}`) that many decimals, but in scientific notation (`1e300`,
/// `-1.5e-300`) where the plain form would run to hundreds of digits; `infinity` and
/// `not a number` for what no input file can hold but a computation can reach.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        if x.is_nan() {
            return f.write_str("not a number");
        }
        if x.is_infinite() {
            return f.write_str(if x > 0.0 { "infinity" } else { "-infinity" });
        }
        let plain = x == 0.0 || (1e-5..1e16).contains(&x.abs());
        match (plain, f.precision()) {
            (true, None) => write!(f, "{x}"),
            (true, Some(p)) => write!(f, "{x:.p$}"),
            (false, None) => write!(f, "{x:e}"),
            (false, Some(p)) => write!(f, "{x:.p$e}"),
        }
    }
}

/// A time \[s\] as messages show it: to the nanosecond, then as [`Num`]: `t = 1.545 s`, not
/// `1.5450000000000002` (sample times are sums of sample periods, which binary fractions carry
/// with a tail no person reads). Beyond a million seconds the number is shown as it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seconds(pub f64);

impl fmt::Display for Seconds {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let t = self.0;
        let shown = if t.abs() < 1e6 { (t * 1e9).round() / 1e9 } else { t };
        fmt::Display::fmt(&Num(shown + 0.0), f)
    }
}

/// `file` as an input file names it: relative to the directory of the file `base` that names
/// it, unless absolute.
pub fn relative_to(base: &Path, file: &str) -> PathBuf {
    let path = Path::new(file);
    if path.is_absolute() {
        path.to_path_buf()
    } else {
        base.parent().unwrap_or(Path::new(".")).join(path)
    }
}

/// The largest input file read \[bytes\] (256 MiB; the largest table `maglev magnet-table`
/// writes, a million nodes, is about 55 MB as CSV).
pub const MAX_INPUT_BYTES: u64 = 256 * 1024 * 1024;

/// Reads an input file as text: a regular file (or a pipe) of at most [`MAX_INPUT_BYTES`]
/// bytes of UTF-8. A directory, a device (`/dev/zero` would be read for ever), a larger file and
/// bytes that are not UTF-8 (placed at their line and column) are errors.
pub fn read_text(path: &Path) -> Result<String, InputError> {
    use std::io::Read;
    let metadata = std::fs::metadata(path).map_err(|e| InputError::unreadable(path, &e))?;
    let kind = metadata.file_type();
    #[cfg(unix)]
    let pipe = std::os::unix::fs::FileTypeExt::is_fifo(&kind);
    #[cfg(not(unix))]
    let pipe = false;
    if kind.is_dir() {
        return Err(InputError::new(path, "", "cannot read file: it is a directory"));
    }
    if !(kind.is_file() || pipe) {
        return Err(InputError::new(
            path,
            "",
            "cannot read file: not a regular file (a device or a socket)",
        ));
    }
    let too_large = || {
        InputError::new(
            path,
            "",
            format!("file larger than the limit of {MAX_INPUT_BYTES} bytes (256 MiB)"),
        )
    };
    if metadata.len() > MAX_INPUT_BYTES {
        return Err(too_large());
    }
    let file = std::fs::File::open(path).map_err(|e| InputError::unreadable(path, &e))?;
    let mut bytes = Vec::with_capacity(metadata.len() as usize);
    file.take(MAX_INPUT_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| InputError::unreadable(path, &e))?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(too_large());
    }
    String::from_utf8(bytes).map_err(|e| {
        let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let byte = e.as_bytes()[valid.len()];
        // The valid part is text: count its lines and characters.
        let before = std::str::from_utf8(valid).unwrap_or_default();
        let line = before.matches('\n').count() + 1;
        let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        InputError::new(path, "", format!("not UTF-8 text (byte 0x{byte:02X})")).at(line, column)
    })
}

/// The text of a JSON input file together with its name, for typed reading and for errors.
#[derive(Debug, Clone)]
pub struct Document {
    file: PathBuf,
    text: String,
}

impl Document {
    /// Reads a JSON file and checks that it is well-formed (see [`Document::parse`]).
    pub fn read(path: &Path) -> Result<Document, InputError> {
        Document::parse(path, &read_text(path)?)
    }

    /// Takes JSON text; `file` is used in error messages only. A UTF-8 byte-order mark at the
    /// start is skipped; text that is not JSON, and a key that occurs twice in one object (JSON
    /// leaves it open, and taking the last one would drop the first in silence), are errors.
    pub fn parse(file: &Path, text: &str) -> Result<Document, InputError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let document = Document { file: file.to_path_buf(), text: text.to_string() };
        let mut deserializer = serde_json::Deserializer::from_str(text);
        let checked = serde::Deserialize::deserialize(&mut deserializer)
            .and_then(|NoDuplicateKeys| deserializer.end());
        checked.map_err(|e| {
            let mut error = document.json_error("", &e);
            if !error.reason.starts_with("not valid JSON") {
                error.reason = format!("not valid JSON: {}", error.reason);
            }
            error
        })?;
        Ok(document)
    }

    /// The file name used in error messages.
    pub fn file(&self) -> &Path {
        &self.file
    }

    /// The text (without a byte-order mark).
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The whole file as a JSON value.
    pub fn value(&self) -> Result<Value, InputError> {
        serde_json::from_str(&self.text).map_err(|e| self.json_error("", &e))
    }

    /// Reads the file into `T` by its serde derive: wrong types, missing fields and unknown
    /// fields are errors that name the field, its line and column, and for an unknown field
    /// the known field it is probably a misspelling of.
    ///
    /// Every input file of the project is an object at the top; anything else is refused here
    /// (serde would read a struct from an array too, with confusing messages).
    pub fn deserialize<T: DeserializeOwned>(&self) -> Result<T, InputError> {
        let found = match self.text.trim_start().chars().next() {
            Some('{') => None,
            Some('[') => Some("an array"),
            Some('"') => Some("a string"),
            Some('t' | 'f') => Some("a boolean"),
            Some('n') => Some("null"),
            _ => Some("a number"),
        };
        if let Some(found) = found {
            return Err(self.error("", format!("expected an object, found {found}")));
        }
        let mut deserializer = serde_json::Deserializer::from_str(&self.text);
        serde_path_to_error::deserialize(&mut deserializer).map_err(|e| {
            let path = e.path().to_string();
            let path = if path == "." { String::new() } else { path };
            self.json_error(&path, e.inner())
        })
    }

    /// Refuses an array where the file's JSON Schema `schema` (as docs/schemas/ ships it)
    /// allows only an object. serde reads a struct from an array too, taking its elements as
    /// the fields in order, so `"stops": [0.002, 0.004]` or a geometry's `"vehicle": [80, ...]`
    /// would be accepted in silence (inside a scenario's magnet or events, buffered by serde,
    /// too). Arrays the schema does not describe are left alone.
    pub fn refuse_arrays_for_objects(&self, schema: &str) -> Result<(), InputError> {
        let schema: Value = serde_json::from_str(schema)
            .map_err(|e| self.error("", format!("the program's schema is not JSON: {e}")))?;
        let value = self.value()?;
        match array_for_object(&value, &[&schema], &schema, String::new()) {
            Some(path) => Err(self.error(&path, "expected an object, found an array")),
            None => Ok(()),
        }
    }

    /// Reads `value`, the part of this document at field `path` (taken out of [`Self::value`]),
    /// into `T`, with errors as from [`Self::deserialize`].
    pub fn deserialize_part<T: DeserializeOwned>(
        &self,
        value: Value,
        path: &str,
    ) -> Result<T, InputError> {
        serde_path_to_error::deserialize(value).map_err(|e| {
            let inner = e.path().to_string();
            let full = match inner.as_str() {
                "." => path.to_string(),
                i if path.is_empty() || i.starts_with('[') => format!("{path}{i}"),
                i => format!("{path}.{i}"),
            };
            let (field, reason) = explain(&self.text, &full, e.inner().to_string());
            self.error(&field, reason)
        })
    }

    /// The top of the document, where field paths start.
    pub fn top(&self) -> Field<'_> {
        Field { doc: self, path: String::new() }
    }

    /// An error about `field` of this document, placed at the field's value in the text; a
    /// field the file leaves out (a default found wanting) at the object that would hold it.
    pub fn error(&self, field: &str, reason: impl Into<String>) -> InputError {
        let error = InputError::new(&self.file, field, reason);
        let mut path = field;
        loop {
            if let Some((line, column)) = locate(&self.text, path) {
                return error.at(line, column);
            }
            if path.is_empty() {
                return error;
            }
            // `a.b[2].c` -> `a.b[2]` -> `a.b` -> `a` -> ``.
            path = &path[..path.rfind(['.', '[']).unwrap_or(0)];
        }
    }

    fn json_error(&self, path: &str, e: &serde_json::Error) -> InputError {
        let message = e.to_string();
        // serde_json appends " at line L column C"; the position goes into the error's own
        // fields instead.
        let reason = match message.rfind(" at line ") {
            Some(i) if e.line() > 0 => message[..i].to_string(),
            _ => message,
        };
        let (field, reason) = explain(&self.text, path, reason);
        // serde_json places an error where it stopped reading, which inside an internally
        // tagged enum (buffered whole) is the end of the object; the field's own place is
        // better wherever the path leads to one.
        let placed = if field.is_empty() { None } else { locate(&self.text, &field) };
        match placed {
            Some((line, column)) => InputError::new(&self.file, field, reason).at(line, column),
            // serde_json counts columns from 0 before the first character of a line (an
            // empty file ends at 1:0); columns here start at 1.
            None if e.line() > 0 => {
                InputError::new(&self.file, field, reason).at(e.line(), e.column().max(1))
            }
            None => InputError::new(&self.file, field, reason),
        }
    }
}

/// Rewrites serde's wording into the project's: "expected a number, found a string", the field
/// a missing or unknown key names, a "did you mean", the limit of a number that overflows.
fn explain(text: &str, path: &str, reason: String) -> (String, String) {
    let inside = |name: &str| {
        if path.is_empty() {
            name.to_string()
        } else {
            format!("{path}.{name}")
        }
    };
    if reason.starts_with("number out of range") {
        let hint = " (numbers must be finite 64-bit floats, of magnitude below 1.8e308)";
        return (String::new(), format!("not valid JSON: {reason}{hint}"));
    }
    if let Some(name) = reason.strip_prefix("missing field `").and_then(|r| r.strip_suffix('`')) {
        return (inside(name), "missing required field".to_string());
    }
    for (prefix, what) in [("unknown field `", "field"), ("unknown variant `", "value")] {
        let Some(rest) = reason.strip_prefix(prefix) else { continue };
        let Some((name, expected)) = rest.split_once('`') else { continue };
        let known: Vec<&str> = expected.split('`').skip(1).step_by(2).collect();
        let suggestion =
            closest(name, &known).map(|k| format!("; did you mean `{k}`?")).unwrap_or_default();
        let shown = shorten(name);
        let list = if known.is_empty() {
            "none are allowed here".to_string()
        } else {
            format!("expected one of: {}", known.join(", "))
        };
        // The path names the unknown key, except inside an internally tagged enum (serde
        // buffers those), where it ends at the enum's object: the key is looked for below it
        // (`magnet.circuit.remanance`, not `magnet.remanance`).
        let names_it = path == name || path.ends_with(&format!(".{name}"));
        let field = if what == "field" && !names_it {
            below(text, path, &|key, _| key == name).unwrap_or_else(|| inside(name))
        } else {
            path.to_string()
        };
        return (field, format!("unknown {what} `{shown}` ({list}){suggestion}"));
    }
    for prefix in ["invalid type: ", "invalid value: "] {
        if let Some((found, expected)) =
            reason.strip_prefix(prefix).and_then(|r| r.split_once(", expected "))
        {
            // Inside an internally tagged enum the path ends at its object: the one member
            // below it holding the value serde names is the field (`magnet.turns`).
            let field = below(text, path, &|_, value| holds(value, found)).unwrap_or(path.into());
            return (
                field,
                format!("expected {}, found {}", expected_kind(expected), found_kind(found)),
            );
        }
    }
    if let Some((length, expected)) =
        reason.strip_prefix("invalid length ").and_then(|r| r.split_once(", expected "))
    {
        let expected = expected
            .strip_prefix("an array of length ")
            .map_or_else(|| expected_kind(expected), |n| format!("{n} elements"));
        return (path.to_string(), format!("expected {expected}, found {length}"));
    }
    // serde_json's word for an array with more elements than a fixed-size one takes.
    if reason == "trailing characters" && !path.is_empty() {
        let found = element_count(text, path).map_or(String::new(), |n| format!(" (found {n})"));
        return (path.to_string(), format!("too many elements{found}"));
    }
    (path.to_string(), reason)
}

/// A key or value of a file as messages show it: whole up to 100 characters, else its start
/// and its length (an unknown key of a megabyte would make a message of a megabyte).
fn shorten(text: &str) -> std::borrow::Cow<'_, str> {
    let length = text.chars().count();
    if length <= 100 {
        return text.into();
    }
    let start: String = text.chars().take(60).collect();
    format!("{start}... ({length} characters)").into()
}

/// What serde expected, in the words of the file format.
fn expected_kind(expected: &str) -> String {
    let kind = match expected {
        "f64" | "f32" => "a number",
        "u64" | "u32" | "u16" | "usize" => "a non-negative integer",
        "a boolean" => "true or false",
        "a sequence" => "an array",
        "a map" => "an object",
        // An enum's name (`"event": 5`).
        "variant identifier" => "a name (a string)",
        e if e.starts_with("struct ") || e.contains("tagged enum") => "an object",
        e if e.starts_with("an array of length ") => {
            return format!("an array of {} elements", &e["an array of length ".len()..])
        }
        e => e,
    };
    kind.to_string()
}

/// What serde found, in the words of the file format.
fn found_kind(found: &str) -> String {
    let value = |prefix: &str| found.strip_prefix(prefix).map(|v| v.trim_matches('`'));
    if let Some(v) = value("string ") {
        format!("a string ({v})")
    } else if let Some(v) = value("integer ").or_else(|| value("floating point ")) {
        format!("a number ({v})")
    } else if let Some(v) = value("boolean ") {
        format!("a boolean ({v})")
    } else {
        match found {
            "sequence" => "an array".to_string(),
            "map" => "an object".to_string(),
            other => other.to_string(),
        }
    }
}

/// The known name closest to `name`, if it is close enough to be a misspelling.
fn closest<'k>(name: &str, known: &[&'k str]) -> Option<&'k str> {
    known
        .iter()
        .map(|k| (strsim::jaro_winkler(name, k), *k))
        .filter(|(score, _)| *score > 0.8)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, k)| k)
}

/// The path of the first array in `value` for which every one of the `schemas` (alternatives
/// that `value` may match) that allows it an object allows no array; `root` holds their `$defs`.
fn array_for_object(
    value: &Value,
    schemas: &[&Value],
    root: &Value,
    path: String,
) -> Option<String> {
    let mut alternatives = Vec::new();
    for s in schemas {
        expand(s, root, &mut alternatives, 0);
    }
    if alternatives.is_empty() {
        return None;
    }
    // A schema without a `type` allows anything.
    let allows = |kind: &str| {
        alternatives.iter().any(|s| match s.get("type") {
            Some(Value::String(t)) => t == kind,
            Some(Value::Array(ts)) => ts.iter().any(|t| t == kind),
            _ => true,
        })
    };
    match value {
        Value::Array(items) => {
            if !allows("array") && allows("object") {
                return Some(path);
            }
            items.iter().enumerate().find_map(|(i, item)| {
                let below: Vec<&Value> = alternatives
                    .iter()
                    .filter_map(|s| {
                        s.get("prefixItems").and_then(|p| p.get(i)).or_else(|| s.get("items"))
                    })
                    .collect();
                array_for_object(item, &below, root, format!("{path}[{i}]"))
            })
        }
        Value::Object(members) => members.iter().find_map(|(key, member)| {
            let below: Vec<&Value> = alternatives
                .iter()
                .filter_map(|s| s.get("properties").and_then(|p| p.get(key)))
                .collect();
            let at = if path.is_empty() { key.clone() } else { format!("{path}.{key}") };
            array_for_object(member, &below, root, at)
        }),
        _ => None,
    }
}

/// The alternatives a schema stands for: `$ref`s resolved (in `root`'s `$defs`), `anyOf` and
/// `oneOf` spread out.
fn expand<'s>(schema: &'s Value, root: &'s Value, out: &mut Vec<&'s Value>, depth: usize) {
    if depth > 64 {
        return;
    }
    if let Some(name) = schema.get("$ref").and_then(Value::as_str) {
        if let Some(target) = name.strip_prefix("#/$defs/").and_then(|n| root["$defs"].get(n)) {
            expand(target, root, out, depth + 1);
        }
        return;
    }
    let mut spread = false;
    for key in ["anyOf", "oneOf"] {
        if let Some(Value::Array(alternatives)) = schema.get(key) {
            for a in alternatives {
                expand(a, root, out, depth + 1);
            }
            spread = true;
        }
    }
    if !spread {
        out.push(schema);
    }
}

/// Line and column (1-based) where the value at `path` starts in `text`, if it is there.
fn locate(text: &str, path: &str) -> Option<(usize, usize)> {
    let value = find(text, path)?;
    let start = jsonc_parser::common::Ranged::start(&value);
    let before = &text[..start];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    Some((line, column))
}

/// The number of elements of the array at `path`.
fn element_count(text: &str, path: &str) -> Option<usize> {
    match find(text, path)? {
        jsonc_parser::ast::Value::Array(array) => Some(array.elements.len()),
        _ => None,
    }
}

/// The path of the one member of an object at or below the object at `path` for which
/// `wanted(key, value)` holds; `None` if there is none, or more than one, or `path` is not an
/// object.
fn below(
    text: &str,
    path: &str,
    wanted: &dyn Fn(&str, &jsonc_parser::ast::Value<'_>) -> bool,
) -> Option<String> {
    use jsonc_parser::ast::Value;
    fn walk(
        value: &Value<'_>,
        path: String,
        wanted: &dyn Fn(&str, &Value<'_>) -> bool,
        found: &mut Vec<String>,
    ) {
        match value {
            Value::Object(object) => {
                for p in &object.properties {
                    let key = p.name.as_str();
                    let at =
                        if path.is_empty() { key.to_string() } else { format!("{path}.{key}") };
                    if wanted(key, &p.value) {
                        found.push(at.clone());
                    }
                    walk(&p.value, at, wanted, found);
                }
            }
            Value::Array(array) => {
                for (i, v) in array.elements.iter().enumerate() {
                    walk(v, format!("{path}[{i}]"), wanted, found);
                }
            }
            _ => {}
        }
    }
    let value = find(text, path)?;
    if !matches!(value, Value::Object(_)) {
        return None;
    }
    let mut found = Vec::new();
    walk(&value, path.to_string(), wanted, &mut found);
    (found.len() == 1).then(|| found.remove(0))
}

/// Whether `value` is the one serde describes as `found` (`string "600"`, `integer `5``,
/// `floating point `1.5``, `boolean `true``).
fn holds(value: &jsonc_parser::ast::Value<'_>, found: &str) -> bool {
    use jsonc_parser::ast::Value;
    let quoted = |prefix: &str| found.strip_prefix(prefix).map(|v| v.trim_matches('`'));
    match value {
        Value::StringLit(s) => found
            .strip_prefix("string ")
            .and_then(|v| serde_json::from_str::<String>(v).ok())
            .is_some_and(|v| v == s.value),
        Value::NumberLit(n) => quoted("integer ")
            .or_else(|| quoted("floating point "))
            .and_then(|v| v.parse::<f64>().ok())
            .is_some_and(|v| n.value.parse::<f64>().is_ok_and(|x| x == v)),
        Value::BooleanLit(b) => quoted("boolean ").is_some_and(|v| v == b.value.to_string()),
        _ => false,
    }
}

/// The value at `path` in the syntax tree of `text`.
fn find<'t>(text: &'t str, path: &str) -> Option<jsonc_parser::ast::Value<'t>> {
    let ast = jsonc_parser::parse_to_ast(text, &Default::default(), &Default::default()).ok()?;
    let mut value = ast.value?;
    for segment in segments(path) {
        value = match (segment, value) {
            (Segment::Key(key), jsonc_parser::ast::Value::Object(object)) => {
                object.properties.into_iter().find(|p| p.name.as_str() == key)?.value
            }
            (Segment::Index(i), jsonc_parser::ast::Value::Array(array)) => {
                array.elements.into_iter().nth(i)?
            }
            _ => return None,
        };
    }
    Some(value)
}

enum Segment<'p> {
    Key(&'p str),
    Index(usize),
}

/// The segments of a `jq`-style path: `a.b[2].c` gives `a`, `b`, `2`, `c`. A path that does not
/// parse gives what parses before it.
fn segments(path: &str) -> Vec<Segment<'_>> {
    let mut out = Vec::new();
    for part in path.split('.').filter(|p| !p.is_empty()) {
        let (key, mut rest) = part.split_once('[').map_or((part, ""), |(k, r)| (k, r));
        if !key.is_empty() {
            out.push(Segment::Key(key));
        }
        while let Some((index, tail)) = rest.split_once(']') {
            match index.parse() {
                Ok(i) => out.push(Segment::Index(i)),
                Err(_) => return out,
            }
            rest = tail.strip_prefix('[').unwrap_or(tail);
        }
    }
    out
}

/// Any JSON value, read only to refuse a key that occurs twice in one object.
struct NoDuplicateKeys;

impl<'de> serde::Deserialize<'de> for NoDuplicateKeys {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(NoDuplicateKeysVisitor)
    }
}

struct NoDuplicateKeysVisitor;

impl<'de> serde::de::Visitor<'de> for NoDuplicateKeysVisitor {
    type Value = NoDuplicateKeys;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a JSON value")
    }

    fn visit_bool<E>(self, _: bool) -> Result<NoDuplicateKeys, E> {
        Ok(NoDuplicateKeys)
    }

    fn visit_i64<E>(self, _: i64) -> Result<NoDuplicateKeys, E> {
        Ok(NoDuplicateKeys)
    }

    fn visit_u64<E>(self, _: u64) -> Result<NoDuplicateKeys, E> {
        Ok(NoDuplicateKeys)
    }

    fn visit_f64<E>(self, _: f64) -> Result<NoDuplicateKeys, E> {
        Ok(NoDuplicateKeys)
    }

    fn visit_str<E>(self, _: &str) -> Result<NoDuplicateKeys, E> {
        Ok(NoDuplicateKeys)
    }

    fn visit_unit<E>(self) -> Result<NoDuplicateKeys, E> {
        Ok(NoDuplicateKeys)
    }

    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        while seq.next_element::<NoDuplicateKeys>()?.is_some() {}
        Ok(NoDuplicateKeys)
    }

    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
        let mut keys = std::collections::HashSet::new();
        while let Some(key) = map.next_key::<String>()? {
            if !keys.insert(key.clone()) {
                return Err(serde::de::Error::custom(format!("duplicate key `{key}`")));
            }
            map.next_value::<NoDuplicateKeys>()?;
        }
        Ok(NoDuplicateKeys)
    }
}

/// A place in a [`Document`]: the field path of a value that has been read into a typed struct,
/// so that the checks of its value can say where it was.
#[derive(Debug, Clone)]
pub struct Field<'a> {
    doc: &'a Document,
    /// Field path, `jq` style.
    pub path: String,
}

impl<'a> Field<'a> {
    /// The member `key` of this object.
    pub fn child(&self, key: &str) -> Field<'a> {
        let path =
            if self.path.is_empty() { key.to_string() } else { format!("{}.{key}", self.path) };
        Field { doc: self.doc, path }
    }

    /// Element `index` of this array.
    pub fn item(&self, index: usize) -> Field<'a> {
        Field { doc: self.doc, path: format!("{}[{index}]", self.path) }
    }

    /// The document this field is in.
    pub fn document(&self) -> &'a Document {
        self.doc
    }

    /// An error about this value.
    pub fn error(&self, reason: impl Into<String>) -> InputError {
        self.doc.error(&self.path, reason)
    }

    /// `read`, the result of reading the file `path` that this field names, with an error that
    /// the file cannot be read at all made an error of this field: the message then says which
    /// field named the file (a misspelt path, an empty one, a directory).
    pub fn named_file<T>(&self, path: &Path, read: Result<T, InputError>) -> Result<T, InputError> {
        read.map_err(|e| match e.reason.strip_prefix("cannot read file: ") {
            Some(why) if e.file == path && e.field.is_empty() && e.line.is_none() => {
                self.error(format!("cannot read `{}`: {why}", path.display()))
            }
            _ => e,
        })
    }

    /// `value` if it is > 0.
    pub fn positive(&self, value: f64) -> Result<f64, InputError> {
        if value > 0.0 {
            Ok(value)
        } else {
            Err(self.error(format!("must be positive, found {}", Num(value))))
        }
    }

    /// `value` if it is >= 0.
    pub fn non_negative(&self, value: f64) -> Result<f64, InputError> {
        if value >= 0.0 {
            Ok(value)
        } else {
            Err(self.error(format!("must not be negative, found {}", Num(value))))
        }
    }

    /// Member `key` of this object, if given, checked positive.
    pub fn positive_opt(&self, key: &str, value: Option<f64>) -> Result<Option<f64>, InputError> {
        value.map(|v| self.child(key).positive(v)).transpose()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_read_as_a_person_writes_them() {
        // 0.1 + 0.2 and a sum of 5 kHz sample periods carry binary tails.
        assert_eq!(Seconds(0.1 + 0.2).to_string(), "0.3");
        assert_eq!(Seconds((0..7725).map(|_| 0.0002).sum::<f64>()).to_string(), "1.545");
        assert_eq!(Seconds(353.75100000000003).to_string(), "353.751");
        assert_eq!(Seconds(2.5e-10).to_string(), "0");
        assert_eq!(Seconds(-0.0).to_string(), "0");
        assert_eq!(Seconds(1e300).to_string(), "1e300");
        assert_eq!(Seconds(f64::INFINITY).to_string(), "infinity");
    }

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Coil {
        turns: f64,
        resistance: f64,
        #[serde(default)]
        taps: Vec<Tap>,
    }

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Tap {
        at: f64,
    }

    fn read(text: &str) -> Result<Coil, InputError> {
        Document::parse(Path::new("coil.json"), text)?.deserialize()
    }

    #[test]
    fn a_misspelt_field_is_named_with_its_position_and_the_likely_meaning() {
        let e = read("{\"turns\": 500,\n  \"resistence\": 2}").unwrap_err();
        assert_eq!(e.field, "resistence");
        assert_eq!(e.line, Some(2));
        assert!(e.reason.contains("did you mean `resistance`?"), "{e}");
        assert!(e.reason.contains("expected one of: turns, resistance, taps"), "{e}");
        assert!(e.to_string().starts_with("coil.json:2:"), "{e}");
        // Nested, and nothing close: no suggestion.
        let e =
            read(r#"{"turns": 1, "resistance": 2, "taps": [{"at": 1}, {"zzz": 2}]}"#).unwrap_err();
        assert_eq!(e.field, "taps[1].zzz");
        assert!(!e.reason.contains("did you mean"), "{e}");
    }

    #[test]
    fn wrong_types_and_missing_fields_name_the_field() {
        let e = read(r#"{"turns": "500", "resistance": 2}"#).unwrap_err();
        assert_eq!(e.field, "turns");
        assert_eq!(e.reason, "expected a number, found a string (\"500\")");
        let e = read(r#"{"turns": 500}"#).unwrap_err();
        assert_eq!((e.field.as_str(), e.reason.as_str()), ("resistance", "missing required field"));
    }

    #[test]
    fn duplicate_keys_bom_and_bad_json() {
        let e = Document::parse(Path::new("f.json"), "{\"a\": 1,\n \"a\": 2}").unwrap_err();
        assert!(e.reason.contains("duplicate key `a`"), "{e}");
        assert_eq!(e.line, Some(2));
        assert!(Document::parse(Path::new("f.json"), "\u{feff}{\"a\": 1}").is_ok());
        let e = Document::parse(Path::new("f.json"), "{\"a\": }").unwrap_err();
        assert!(e.reason.starts_with("not valid JSON"), "{e}");
        let e = Document::parse(Path::new("f.json"), "[1e999]").unwrap_err();
        assert!(e.reason.contains("finite 64-bit"), "{e}");
        let e = Document::parse(Path::new("f.json"), "{} {}").unwrap_err();
        assert!(e.line.is_some(), "{e}");
    }

    #[test]
    fn input_files_that_are_not_text_files_are_refused_without_reading_them_whole() {
        let dir = std::env::temp_dir().join(format!("maglev-read-text-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let e = read_text(&dir).unwrap_err();
        assert!(e.reason.contains("directory"), "{e}");
        #[cfg(unix)]
        {
            // A device never ends: it is refused, not read.
            let e = read_text(Path::new("/dev/zero")).unwrap_err();
            assert!(e.reason.contains("not a regular file"), "{e}");
        }
        let file = dir.join("latin1.json");
        std::fs::write(&file, b"{\n  \"name\": \"caf\xe9\"}").unwrap();
        let e = read_text(&file).unwrap_err();
        assert_eq!((e.line, e.column), (Some(2), Some(15)), "{e}");
        assert!(e.reason.contains("not UTF-8 text (byte 0xE9)"), "{e}");
        std::fs::write(&file, "{}").unwrap();
        assert_eq!(read_text(&file).unwrap(), "{}");
        std::fs::remove_dir_all(&dir).unwrap();
        // An empty file ends at column 1, not 0.
        let e = Document::parse(Path::new("empty.json"), "").unwrap_err();
        assert_eq!((e.line, e.column), (Some(1), Some(1)), "{e}");
    }

    /// Inside an internally tagged enum serde's path ends at the enum's object; the field is
    /// found below it.
    #[test]
    fn fields_inside_internally_tagged_enums_are_named_whole() {
        #[derive(Debug, serde::Deserialize)]
        #[serde(tag = "model", deny_unknown_fields)]
        #[allow(dead_code)]
        enum Magnet {
            #[serde(rename = "hybrid")]
            Hybrid { circuit: Option<Coil> },
            #[serde(rename = "electro")]
            Electro { turns: Option<f64> },
        }
        #[derive(Debug, serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct File {
            magnet: Magnet,
        }
        let read = |text: &str| {
            Document::parse(Path::new("s.json"), text).unwrap().deserialize::<File>().unwrap_err()
        };
        let e = read(
            r#"{"magnet": {"model": "hybrid", "circuit": {"turns": 1, "resistance": 2, "tunrs": 3}}}"#,
        );
        assert_eq!(e.field, "magnet.circuit.tunrs", "{e}");
        let e = read(r#"{"magnet": {"model": "electro", "turns": "600"}}"#);
        assert_eq!(e.field, "magnet.turns", "{e}");
        assert!(e.reason.contains("expected a number, found a string"), "{e}");
    }

    /// serde reads a struct from an array, field by field; the schema says where an object is
    /// wanted.
    #[test]
    fn arrays_where_the_schema_wants_objects_are_refused() {
        let schema = r##"{ "type": "object", "properties": {
            "coil": { "anyOf": [{ "$ref": "#/$defs/Coil" }, { "type": "null" }] },
            "taps": { "type": "array", "items": { "$ref": "#/$defs/Coil" } },
            "poles": { "type": "array", "items": { "anyOf": [{ "type": "number" },
                       { "type": "array", "items": { "type": "number" } }] } } },
            "$defs": { "Coil": { "type": "object", "properties": { "at": { "type": "number" } } } } }"##;
        let check = |text: &str| {
            Document::parse(Path::new("f.json"), text).unwrap().refuse_arrays_for_objects(schema)
        };
        assert!(
            check(r#"{"coil": {"at": 1}, "taps": [{"at": 2}], "poles": [-1, [-2, 3]]}"#).is_ok()
        );
        assert!(check(r#"{"coil": null, "other": [1, 2]}"#).is_ok());
        let e = check(r#"{"coil": [600, 2]}"#).unwrap_err();
        assert_eq!(
            (e.field.as_str(), e.reason.as_str()),
            ("coil", "expected an object, found an array")
        );
        assert_eq!(check(r#"{"taps": [{"at": 1}, [2]]}"#).unwrap_err().field, "taps[1]");
        assert_eq!(check("[1, 2]").unwrap_err().field, "");
    }

    #[test]
    fn long_keys_are_shortened_in_messages() {
        let key = "k".repeat(100_000);
        let e = read(&format!("{{\"turns\": 1, \"resistance\": 2, \"{key}\": 3}}")).unwrap_err();
        assert_eq!(e.field, key);
        let shown = e.to_string();
        assert!(shown.len() < 400, "{} characters", shown.len());
        assert!(shown.contains("(100000 characters)"), "{shown}");
    }

    #[test]
    fn numbers_in_messages_are_short() {
        assert_eq!(Num(0.0025).to_string(), "0.0025");
        assert_eq!(Num(-60.0).to_string(), "-60");
        assert_eq!(Num(1e300).to_string(), "1e300");
        assert_eq!(Num(-1e-300).to_string(), "-1e-300");
        assert_eq!(format!("{:.3}", Num(196.2)), "196.200");
        assert_eq!(format!("{:.3}", Num(2.4526e301)), "2.453e301");
        assert_eq!(format!("{:.3}", Num(f64::NEG_INFINITY)), "-infinity");
        assert_eq!(Num(f64::NAN).to_string(), "not a number");
        let doc = Document::parse(Path::new("f.json"), "{\"g\": -1e-300}").unwrap();
        let e = doc.top().child("g").positive(-1e-300).unwrap_err();
        assert!(e.to_string().ends_with("must be positive, found -1e-300"), "{e}");
    }

    #[test]
    fn checks_of_values_are_placed_at_the_value() {
        let doc = Document::parse(
            Path::new("f.json"),
            "{\n  \"points\": [\n    {\"mass\": 1},\n    {\"mass\": -1}\n  ]\n}",
        )
        .unwrap();
        let e = doc.top().child("points").item(1).child("mass").positive(-1.0).unwrap_err();
        assert_eq!(
            e.to_string(),
            "f.json:4:14: field `points[1].mass`: must be positive, found -1"
        );
        // A field the file leaves out is placed at the object that would hold it.
        let e = doc.error("points[1].inertia", "x");
        assert_eq!((e.line, e.column), (Some(4), Some(5)), "{e}");
        assert_eq!(doc.error("nowhere[3]", "x").line, Some(1));
        // Text that is not JSON has no places.
        let bad = Document { file: "f.json".into(), text: "{".into() };
        assert_eq!(bad.error("a.b", "x").line, None);
    }
}
