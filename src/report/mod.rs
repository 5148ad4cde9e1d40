//! Output files: CSV tables, JSON summaries, Markdown reports and the data of the pictures,
//! built from library results and never containing a non-finite number. Writing them to disk
//! is [`crate::io`]'s job.

pub mod finite;

pub mod design;
pub mod design_md;
pub mod map;
pub mod response;
pub mod study;
pub mod timedomain;
pub mod units;

use std::fmt::Write as _;

/// An output could not be produced.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("cannot write {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("refusing to write {what}: non-finite value in column `{column}` (row {row})")]
    NonFinite {
        what: String,
        column: String,
        row: usize,
    },
    #[error("refusing to write {what}: the non-finite token `{token}` on line {line}")]
    NonFiniteToken {
        what: String,
        token: String,
        line: usize,
    },
    #[error("cannot serialise {what}: {message}")]
    Serialise { what: String, message: String },
    #[error("cannot draw {what}: {source}")]
    Plot {
        what: String,
        source: crate::plot::PlotError,
    },
}

/// Format a float so that it reads back exactly: plain decimal for ordinary magnitudes,
/// exponent notation for very large or small ones.
pub fn fmt_num(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || (1e-4..1e15).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// A CSV table under construction; every number is checked to be finite.
pub struct Table {
    what: String,
    header: Vec<String>,
    text: String,
    rows: usize,
}

/// A table cell.
pub enum Cell {
    Num(f64),
    Int(i64),
    Text(String),
}

impl Table {
    pub fn new(what: &str, header: Vec<String>) -> Table {
        let mut text = header.join(",");
        text.push('\n');
        Table {
            what: what.to_string(),
            header,
            text,
            rows: 0,
        }
    }

    pub fn push(&mut self, cells: &[Cell]) -> Result<(), OutputError> {
        debug_assert_eq!(cells.len(), self.header.len());
        for (i, c) in cells.iter().enumerate() {
            if i > 0 {
                self.text.push(',');
            }
            match c {
                Cell::Num(v) => {
                    if !v.is_finite() {
                        return Err(OutputError::NonFinite {
                            what: self.what.clone(),
                            column: self.header[i].clone(),
                            row: self.rows + 1,
                        });
                    }
                    self.text.push_str(&fmt_num(*v));
                }
                Cell::Int(v) => {
                    let _ = write!(self.text, "{v}");
                }
                Cell::Text(s) => self.text.push_str(s),
            }
        }
        self.text.push('\n');
        self.rows += 1;
        Ok(())
    }

    pub fn into_string(self) -> String {
        self.text
    }
}

/// Serialise to pretty JSON, refusing non-finite numbers.
pub fn to_json<T: serde::Serialize>(what: &str, v: &T) -> Result<String, OutputError> {
    finite::check(v).map_err(|e| OutputError::NonFinite {
        what: what.to_string(),
        column: e.0,
        row: 0,
    })?;
    serde_json::to_string_pretty(v)
        .map(|mut s| {
            s.push('\n');
            s
        })
        .map_err(|e| OutputError::Serialise {
            what: what.to_string(),
            message: e.to_string(),
        })
}
