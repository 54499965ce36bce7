//! Pipeline tests live in `tests/tests/`.
