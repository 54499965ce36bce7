//! JSON Pointers (RFC 6901): the address of the number a study parameter sets in a scenario.

use serde_json::Value;

/// The reference tokens of a pointer such as `/timeline/1/mass`, with `~1` and `~0` unescaped.
pub(crate) fn tokens(pointer: &str) -> Result<Vec<String>, String> {
    if pointer.is_empty() {
        return Err("the empty pointer names the whole scenario, not a number in it".into());
    }
    let Some(rest) = pointer.strip_prefix('/') else {
        return Err(format!("`{pointer}` is not a JSON Pointer (it must start with `/`)"));
    };
    rest.split('/')
        .map(|t| {
            // `~` must be followed by 0 or 1 (RFC 6901, section 3).
            let mut out = String::with_capacity(t.len());
            let mut chars = t.chars();
            while let Some(c) = chars.next() {
                match (c, c == '~') {
                    (_, false) => out.push(c),
                    (_, true) => match chars.next() {
                        Some('0') => out.push('~'),
                        Some('1') => out.push('/'),
                        _ => return Err(format!("`{pointer}`: `~` must be followed by 0 or 1")),
                    },
                }
            }
            Ok(out)
        })
        .collect()
}

/// Sets the number at `pointer` in `document`, as a study parameter does: it may replace only
/// a number (or a `null`). Every step but the last must exist; the last may add a member to an
/// object (an optional field the scenario left out), but not an element to an array.
pub(crate) fn set(document: &mut Value, pointer: &str, number: f64) -> Result<(), String> {
    // A whole number is written as an integer, so that integer fields (`/seed`) take it.
    let value = if number.fract() == 0.0 && number.abs() < 2f64.powi(53) {
        Value::from(number as i64)
    } else {
        serde_json::Number::from_f64(number)
            .map(Value::Number)
            .ok_or_else(|| format!("`{pointer}`: {number} is not a finite number"))?
    };
    place(document, pointer, value, check_replaceable)
}

/// Sets any JSON `value` at `pointer` in `document` (the Python package's
/// `scenario["/load/mass"] = 40.0`): the same walk as a study parameter's, replacing whatever
/// is there; the scenario's own check then says whether the value fits.
pub fn set_value(document: &mut Value, pointer: &str, value: Value) -> Result<(), String> {
    place(document, pointer, value, |_, _| Ok(()))
}

/// Puts `value` at `pointer` once `check(pointer, existing)` accepts what it replaces.
fn place(
    document: &mut Value,
    pointer: &str,
    value: Value,
    check: impl Fn(&str, &Value) -> Result<(), String>,
) -> Result<(), String> {
    let tokens = tokens(pointer)?;
    let (last, parents) = tokens.split_last().expect("a pointer has at least one token");
    let mut at = document;
    let mut walked = String::new();
    for token in parents {
        walked.push('/');
        walked.push_str(token);
        // A member the base scenario leaves to its default (`/stops/lower_gap` of a scenario
        // without `stops`) is made; the scenario's own check refuses a name it does not know.
        if let Value::Object(map) = at {
            map.entry(token.clone()).or_insert_with(|| Value::Object(Default::default()));
        }
        at = child(at, token).ok_or_else(|| {
            format!("`{pointer}`: the scenario has nothing at `{walked}` to go into")
        })?;
    }
    match at {
        Value::Object(map) => {
            if let Some(existing) = map.get(last) {
                check(pointer, existing)?;
            }
            map.insert(last.clone(), value);
            Ok(())
        }
        Value::Array(items) => {
            let len = items.len();
            let slot = index(last, len).and_then(|i| items.get_mut(i)).ok_or_else(|| {
                format!("`{pointer}`: the array has {len} elements, no element `{last}`")
            })?;
            check(pointer, slot)?;
            *slot = value;
            Ok(())
        }
        other => Err(format!(
            "`{pointer}`: `{}` is {}, which has no member `{last}`",
            if parents.is_empty() { "/".to_string() } else { walked },
            kind(other)
        )),
    }
}

fn child<'v>(value: &'v mut Value, token: &str) -> Option<&'v mut Value> {
    match value {
        Value::Object(map) => map.get_mut(token),
        Value::Array(items) => {
            let i = index(token, items.len())?;
            items.get_mut(i)
        }
        _ => None,
    }
}

/// An array index token: digits without a leading zero (RFC 6901), in range.
fn index(token: &str, len: usize) -> Option<usize> {
    let well_formed = !token.is_empty()
        && token.chars().all(|c| c.is_ascii_digit())
        && (token == "0" || !token.starts_with('0'));
    token.parse().ok().filter(|&i| well_formed && i < len)
}

/// A parameter replaces a number (or a `null`), never an object, array, string or boolean:
/// replacing `/timeline/1` by a number would make a scenario with a broken event.
fn check_replaceable(pointer: &str, existing: &Value) -> Result<(), String> {
    match existing {
        Value::Number(_) | Value::Null => Ok(()),
        other => Err(format!("`{pointer}` holds {}, not a number", kind(other))),
    }
}

fn kind(value: &Value) -> &'static str {
    match value {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn sets_numbers_in_objects_and_arrays() {
        let mut v = json!({ "timeline": [{ "time": 1 }, { "mass": 25.0, "position": [0, 0, 0.25] }],
                            "a/b": { "m~n": 1 } });
        set(&mut v, "/timeline/1/mass", 10.0).unwrap();
        set(&mut v, "/timeline/1/position/0", -0.3).unwrap();
        set(&mut v, "/a~1b/m~0n", 2.0).unwrap();
        set(&mut v, "/seed", 7.0).unwrap();
        assert_eq!(v["timeline"][1]["mass"], json!(10));
        assert_eq!(v["timeline"][1]["position"], json!([-0.3, 0, 0.25]));
        assert_eq!(v["a/b"]["m~n"], json!(2));
        assert_eq!(v["seed"], json!(7));
    }

    #[test]
    fn refuses_what_it_cannot_set() {
        let mut v = json!({ "timeline": [{ "mass": 1 }], "geometry": "g.json" });
        let cases = [
            ("timeline/0/mass", "must start with `/`"),
            ("", "whole scenario"),
            ("/timeline/1/mass", "nothing at `/timeline/1`"),
            ("/timeline/01/mass", "nothing at `/timeline/01`"),
            ("/timeline/0/mass/x", "is a number, which has no member"),
            ("/timeline/3", "no element `3`"),
            ("/timeline/0", "holds an object"),
            ("/geometry", "holds a string"),
            ("/a~2b", "followed by 0 or 1"),
        ];
        for (pointer, words) in cases {
            let e = set(&mut v, pointer, 1.0).unwrap_err();
            assert!(e.contains(words), "{pointer}: {e}");
        }
        assert!(set(&mut v, "/timeline/0/mass", f64::NAN).unwrap_err().contains("not a finite"));
    }

    #[test]
    fn makes_the_objects_a_default_leaves_out() {
        let mut v = json!({ "timeline": [{ "mass": 1 }] });
        set(&mut v, "/stops/lower_gap", 0.0035).unwrap();
        set(&mut v, "/magnet/errors/force_scale", 1.1).unwrap();
        assert_eq!(v["stops"], json!({ "lower_gap": 0.0035 }));
        assert_eq!(v["magnet"], json!({ "errors": { "force_scale": 1.1 } }));
        // Not array elements: an index beyond the array stays an error.
        assert!(set(&mut v, "/timeline/1/mass", 1.0).unwrap_err().contains("nothing at"));
    }
}
