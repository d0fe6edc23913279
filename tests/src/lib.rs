//! Cross-crate and multi-process tests of the whole system; the tests live under
//! `tests/tests/`, and this library will hold what they share (process helpers, unique
//! service names) once there is more than one of them.
