//! Input and output: problem files, CSV/JSON writers, atomic file replacement.
//! The only part of the library that touches the file system.

pub mod finite;
pub mod output;
pub mod problem;
