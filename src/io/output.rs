//! Output files: CSV tables and JSON summaries, written atomically (temporary file, then rename),
//! never containing a non-finite number.

use crate::hbm::{basis, Hbm};
use crate::model::COORDINATES;
use crate::sweep::FrequencyResponse;
use std::fmt::Write as _;
use std::path::Path;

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
    #[error("cannot serialise {what}: {message}")]
    Serialise { what: String, message: String },
}

/// Write `contents` to `path` atomically: a temporary file in the same directory, flushed, then
/// renamed over the target. Creates the directory if needed.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<(), OutputError> {
    use std::io::Write;
    let err = |e: std::io::Error| OutputError::Io {
        path: path.display().to_string(),
        source: e,
    };
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty());
    if let Some(d) = dir {
        std::fs::create_dir_all(d).map_err(err)?;
    }
    let file_name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = path.with_file_name(format!(".{file_name}.tmp{}", std::process::id()));
    {
        let mut f = std::fs::File::create(&tmp).map_err(err)?;
        f.write_all(contents).map_err(err)?;
        f.sync_all().map_err(err)?;
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        err(e)
    })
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

/// Column names of the harmonic coefficients of a coordinate with `h` harmonics.
pub fn harmonic_columns(name: &str, h: usize) -> Vec<String> {
    let mut v = vec![format!("{name}_m")];
    for k in 1..=h {
        v.push(format!("{name}_cos{k}"));
        v.push(format!("{name}_sin{k}"));
    }
    v
}

/// `branch.csv`: one row per branch point (columns documented in the README).
pub fn branch_csv(resp: &FrequencyResponse, sys: &mut Hbm) -> Result<String, OutputError> {
    let h = sys.harmonics();
    let mut header: Vec<String> = [
        "omega",
        "lambda_mean",
        "lambda_amp",
        "lambda_min",
        "lambda_max",
        "stable",
        "impact",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for c in COORDINATES {
        header.extend(harmonic_columns(c, h));
    }
    for k in 1..=h {
        header.push(format!("lambda_h{k}"));
    }
    for c in [
        "max_re_exponent",
        "hill_consistent",
        "event",
        "arclength",
        "iterations",
    ] {
        header.push(c.to_string());
    }
    let mut t = Table::new("branch.csv", header);
    for p in &resp.points {
        let mut cells = vec![
            Cell::Num(p.omega()),
            Cell::Num(p.lambda_mean()),
            Cell::Num(p.lambda_amp()),
            Cell::Num(p.lambda_min),
            Cell::Num(p.lambda_max),
            Cell::Int(p.stable as i64),
            Cell::Text(p.impact.label().to_string()),
        ];
        for coord in sys.coordinates(p.lambda(), p.omega()) {
            cells.extend(coord.into_iter().map(Cell::Num));
        }
        for k in 1..=h {
            cells.push(Cell::Num(basis::amplitude(p.lambda(), k)));
        }
        cells.push(Cell::Num(p.stability.max_re));
        cells.push(Cell::Int(p.stability.consistent as i64));
        cells.push(Cell::Text(
            p.event.map(|e| e.name()).unwrap_or("").to_string(),
        ));
        cells.push(Cell::Num(p.point.s));
        cells.push(Cell::Int(p.point.iterations as i64));
        t.push(&cells)?;
    }
    Ok(t.into_string())
}

/// Serialise to pretty JSON, refusing non-finite numbers.
pub fn to_json<T: serde::Serialize>(what: &str, v: &T) -> Result<String, OutputError> {
    super::finite::check(v).map_err(|e| OutputError::NonFinite {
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
