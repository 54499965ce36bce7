//! Reading JSON input files with errors that name the file, the field and the reason.
//!
//! Every input file of the project (geometry, state, scenario, magnet table) is read through
//! [`Document`] and [`Node`], so that a user who mistypes a field gets one line telling where and why,
//! never a panic. Field paths are written the way `jq` would: `points[3].position`.

use std::fmt;
use std::path::{Path, PathBuf};

use serde_json::Value;

/// An error in an input file: which file, which field, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct InputError {
    /// The file the value came from (or a label such as `<string>`).
    pub file: PathBuf,
    /// Path of the offending field, e.g. `points[2].position`; empty for the whole file.
    pub field: String,
    /// What is wrong, in words.
    pub reason: String,
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.field.is_empty() {
            write!(f, "{}: {}", self.file.display(), self.reason)
        } else {
            write!(f, "{}: field `{}`: {}", self.file.display(), self.field, self.reason)
        }
    }
}

impl std::error::Error for InputError {}

/// A parsed JSON file together with its name, for error messages.
#[derive(Debug, Clone)]
pub struct Document {
    file: PathBuf,
    root: Value,
}

impl Document {
    /// Reads and parses a JSON file.
    pub fn read(path: &Path) -> Result<Document, InputError> {
        let text = std::fs::read_to_string(path).map_err(|e| InputError {
            file: path.to_path_buf(),
            field: String::new(),
            reason: format!("cannot read file: {e}"),
        })?;
        Document::parse(path, &text)
    }

    /// Parses JSON text; `file` is used in error messages only. A UTF-8 byte-order mark at the
    /// start is skipped; a key that occurs twice in one object is an error (JSON leaves it
    /// open, and taking the last one would drop the first in silence).
    pub fn parse(file: &Path, text: &str) -> Result<Document, InputError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let root = serde_json::from_str::<Strict>(text).map(|s| s.0).map_err(|e| {
            // serde_json rejects a literal such as 1e999 (JSON has no infinities) with a bare
            // "number out of range"; say what the limit is.
            let hint = if e.to_string().starts_with("number out of range") {
                " (numbers must be finite 64-bit floats, of magnitude below 1.8e308)"
            } else {
                ""
            };
            InputError {
                file: file.to_path_buf(),
                field: String::new(),
                reason: format!("not valid JSON: {e}{hint}"),
            }
        })?;
        Ok(Document { file: file.to_path_buf(), root })
    }

    /// The file name used in error messages.
    pub fn file(&self) -> &Path {
        &self.file
    }

    /// The top-level value.
    pub fn top(&self) -> Node<'_> {
        Node { doc: self, path: String::new(), value: &self.root }
    }

    /// An error about `field` of this document.
    pub fn error(&self, field: &str, reason: impl Into<String>) -> InputError {
        InputError { file: self.file.clone(), field: field.to_string(), reason: reason.into() }
    }
}

/// A JSON value read with duplicate keys refused.
struct Strict(Value);

impl<'de> serde::Deserialize<'de> for Strict {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Strict, D::Error> {
        deserializer.deserialize_any(StrictVisitor).map(Strict)
    }
}

struct StrictVisitor;

impl<'de> serde::de::Visitor<'de> for StrictVisitor {
    type Value = Value;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a JSON value")
    }

    fn visit_bool<E>(self, v: bool) -> Result<Value, E> {
        Ok(Value::Bool(v))
    }

    fn visit_i64<E>(self, v: i64) -> Result<Value, E> {
        Ok(Value::from(v))
    }

    fn visit_u64<E>(self, v: u64) -> Result<Value, E> {
        Ok(Value::from(v))
    }

    fn visit_f64<E>(self, v: f64) -> Result<Value, E> {
        Ok(Value::from(v))
    }

    fn visit_str<E>(self, v: &str) -> Result<Value, E> {
        Ok(Value::String(v.to_string()))
    }

    fn visit_string<E>(self, v: String) -> Result<Value, E> {
        Ok(Value::String(v))
    }

    fn visit_unit<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }

    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Value, A::Error> {
        let mut items = Vec::new();
        while let Some(Strict(item)) = seq.next_element()? {
            items.push(item);
        }
        Ok(Value::Array(items))
    }

    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Value, A::Error> {
        let mut object = serde_json::Map::new();
        while let Some(key) = map.next_key::<String>()? {
            if object.contains_key(&key) {
                return Err(serde::de::Error::custom(format!("duplicate key `{key}`")));
            }
            let Strict(value) = map.next_value()?;
            object.insert(key, value);
        }
        Ok(Value::Object(object))
    }
}

/// A value inside a [`Document`], remembering its field path for error messages.
#[derive(Debug, Clone)]
pub struct Node<'a> {
    doc: &'a Document,
    /// Field path of this value.
    pub path: String,
    value: &'a Value,
}

fn type_name(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

impl<'a> Node<'a> {
    /// An error about this value.
    pub fn error(&self, reason: impl Into<String>) -> InputError {
        self.doc.error(&self.path, reason)
    }

    /// The raw JSON value.
    pub fn value(&self) -> &'a Value {
        self.value
    }

    fn child_path(&self, key: &str) -> String {
        if self.path.is_empty() {
            key.to_string()
        } else {
            format!("{}.{}", self.path, key)
        }
    }

    /// True if this is an object that has `key`.
    pub fn has(&self, key: &str) -> bool {
        self.value.get(key).is_some_and(|v| !v.is_null())
    }

    /// A required member of an object.
    pub fn get(&self, key: &str) -> Result<Node<'a>, InputError> {
        let obj = self.value.as_object().ok_or_else(|| {
            self.error(format!("expected an object, found {}", type_name(self.value)))
        })?;
        match obj.get(key) {
            Some(v) if !v.is_null() => {
                Ok(Node { doc: self.doc, path: self.child_path(key), value: v })
            }
            _ => Err(self.doc.error(&self.child_path(key), "missing required field")),
        }
    }

    /// An optional member of an object (`null` counts as absent).
    pub fn get_opt(&self, key: &str) -> Result<Option<Node<'a>>, InputError> {
        if self.has(key) {
            self.get(key).map(Some)
        } else if self.value.is_object() {
            Ok(None)
        } else {
            Err(self.error(format!("expected an object, found {}", type_name(self.value))))
        }
    }

    /// Members of an object in file order.
    pub fn entries(&self) -> Result<Vec<(String, Node<'a>)>, InputError> {
        let obj = self.value.as_object().ok_or_else(|| {
            self.error(format!("expected an object, found {}", type_name(self.value)))
        })?;
        Ok(obj
            .iter()
            .map(|(k, v)| (k.clone(), Node { doc: self.doc, path: self.child_path(k), value: v }))
            .collect())
    }

    /// Elements of an array.
    pub fn elements(&self) -> Result<Vec<Node<'a>>, InputError> {
        let arr = self.value.as_array().ok_or_else(|| {
            self.error(format!("expected an array, found {}", type_name(self.value)))
        })?;
        Ok(arr
            .iter()
            .enumerate()
            .map(|(i, v)| Node { doc: self.doc, path: format!("{}[{}]", self.path, i), value: v })
            .collect())
    }

    /// A finite number.
    pub fn f64(&self) -> Result<f64, InputError> {
        match self.value.as_f64() {
            Some(x) if x.is_finite() => Ok(x),
            Some(_) => Err(self.error("number is not finite")),
            None => Err(self.error(format!("expected a number, found {}", type_name(self.value)))),
        }
    }

    /// A finite number that must be > 0.
    pub fn positive(&self) -> Result<f64, InputError> {
        let x = self.f64()?;
        if x > 0.0 {
            Ok(x)
        } else {
            Err(self.error(format!("must be positive, found {x}")))
        }
    }

    /// A finite number that must be >= 0.
    pub fn non_negative(&self) -> Result<f64, InputError> {
        let x = self.f64()?;
        if x >= 0.0 {
            Ok(x)
        } else {
            Err(self.error(format!("must not be negative, found {x}")))
        }
    }

    /// A non-negative integer.
    pub fn usize(&self) -> Result<usize, InputError> {
        self.value.as_u64().map(|x| x as usize).ok_or_else(|| {
            self.error(format!("expected a non-negative integer, found {}", self.value))
        })
    }

    /// A boolean.
    pub fn bool(&self) -> Result<bool, InputError> {
        self.value.as_bool().ok_or_else(|| {
            self.error(format!("expected true or false, found {}", type_name(self.value)))
        })
    }

    /// A string.
    pub fn str(&self) -> Result<&'a str, InputError> {
        self.value.as_str().ok_or_else(|| {
            self.error(format!("expected a string, found {}", type_name(self.value)))
        })
    }

    /// An array of exactly `N` finite numbers.
    pub fn array<const N: usize>(&self) -> Result<[f64; N], InputError> {
        let elems = self.elements()?;
        if elems.len() != N {
            return Err(self.error(format!("expected {N} numbers, found {}", elems.len())));
        }
        let mut out = [0.0; N];
        for (o, e) in out.iter_mut().zip(&elems) {
            *o = e.f64()?;
        }
        Ok(out)
    }

    /// A list of finite numbers of any length.
    pub fn numbers(&self) -> Result<Vec<f64>, InputError> {
        self.elements()?.iter().map(|e| e.f64()).collect()
    }

    /// A 3x3 matrix given as three rows of three numbers.
    pub fn matrix3(&self) -> Result<[[f64; 3]; 3], InputError> {
        let rows = self.elements()?;
        if rows.len() != 3 {
            return Err(
                self.error(format!("expected 3 rows of 3 numbers, found {} rows", rows.len()))
            );
        }
        let mut out = [[0.0; 3]; 3];
        for (o, r) in out.iter_mut().zip(&rows) {
            *o = r.array::<3>()?;
        }
        Ok(out)
    }

    /// Rejects members of an object other than `allowed`, so that a misspelt optional field
    /// is reported instead of silently ignored.
    pub fn only(&self, allowed: &[&str]) -> Result<(), InputError> {
        for (key, node) in self.entries()? {
            if !allowed.contains(&key.as_str()) {
                return Err(
                    node.error(format!("unknown field (expected one of: {})", allowed.join(", ")))
                );
            }
        }
        Ok(())
    }
}
