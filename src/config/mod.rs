//! Problem files (TOML): the file format ([`file`]), `--set` and command-line overrides, and the
//! one validation pass ([`build`]) that turns a file into a [`Problem`].
//!
//! Unknown keys are rejected with their line; every value is range-checked with a message that
//! names the key, the value, the allowed range, and where it came from: the file and line, the
//! `--set` argument, or the command-line flag the user typed. See the README for the keys.

mod build;
pub mod file;

use crate::check::RangeError;
use crate::design::{BacklashFloor, Band, DesignConfig};
use crate::map::MapConfig;
use crate::model::Model;
use crate::response::SweepConfig;
use crate::timedomain::SteadySettings;
use crate::units::{Conversion, UnitsError};
use std::path::{Path, PathBuf};

/// A problem-file error, naming the file (or the argument), the key and the line.
#[derive(Debug, thiserror::Error)]
pub enum ProblemError {
    #[error("cannot read problem file {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
    #[error("{file}{}: {source}", line.map(|l| format!(", line {l}")).unwrap_or_default())]
    Range {
        file: String,
        line: Option<usize>,
        source: RangeError,
    },
    #[error("{file}{}: {source}", line.map(|l| format!(", line {l}")).unwrap_or_default())]
    Units {
        file: String,
        line: Option<usize>,
        source: Box<UnitsError>,
    },
    /// An error in what an override introduced, named as the user typed it.
    #[error("{origin}: {message}")]
    Override { origin: String, message: String },
    /// A build error before it is attributed to a file line or an override.
    #[error(transparent)]
    Unattributed(#[from] Unattributed),
}

/// An error of the build, not yet attributed.
#[derive(Debug, thiserror::Error)]
pub enum Unattributed {
    #[error(transparent)]
    Range(RangeError),
    #[error(transparent)]
    Units(Box<UnitsError>),
}

impl From<RangeError> for ProblemError {
    fn from(e: RangeError) -> Self {
        ProblemError::Unattributed(Unattributed::Range(e))
    }
}

impl From<UnitsError> for ProblemError {
    fn from(e: UnitsError) -> Self {
        ProblemError::Unattributed(Unattributed::Units(Box::new(e)))
    }
}

/// A value set on top of the file: by `--set section.key=value`, or by a command-line flag
/// (then errors name the flag as typed, not the key).
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    /// Dotted key, e.g. `model.b` or `design.weights.peak_amp`.
    pub key: String,
    pub value: toml::Value,
    /// What the user typed, e.g. `--set model.b=0.5` or `--b-range 0.5,0.2`.
    pub origin: String,
    /// Set by a flag: errors omit the key the user never typed.
    pub flag: bool,
}

impl Override {
    /// Parse `section.key=value` (value in TOML syntax, or a bare string if it is not one).
    pub fn set(arg: &str) -> Result<Override, ProblemError> {
        // A long value (a list of thousands of entries) is shown by its start only.
        let origin = match arg.char_indices().nth(72) {
            Some((i, _)) => format!("--set {}…", &arg[..i]),
            None => format!("--set {arg}"),
        };
        let err = |message: String| ProblemError::Override {
            origin: origin.clone(),
            message,
        };
        let (key, value) = arg
            .split_once('=')
            .ok_or_else(|| err("expected section.key=value".into()))?;
        let key = key.trim();
        let path: Vec<&str> = key.split('.').collect();
        if path.len() < 2 || path.iter().any(|p| p.is_empty()) {
            return Err(err(format!(
                "key `{key}` must have the form section.key or section.table.key (e.g. \
                 model.b, design.weights.peak_amp)"
            )));
        }
        let value = value.trim();
        let parsed = match format!("v = {value}").parse::<toml::Table>() {
            Ok(mut t) => t
                .remove("v")
                .unwrap_or(toml::Value::String(value.to_string())),
            Err(_) => toml::Value::String(value.to_string()),
        };
        Ok(Override {
            key: key.to_string(),
            value: parsed,
            origin,
            flag: false,
        })
    }

    /// A value set by the flag `flag` typed as `typed`.
    pub fn flag(flag: &str, typed: &str, key: &str, value: toml::Value) -> Override {
        Override {
            key: key.to_string(),
            value,
            origin: format!("{flag} {typed}"),
            flag: true,
        }
    }

    /// Set the value in the document, creating the tables of its path.
    fn apply(&self, doc: &mut toml::Table) -> Result<(), ProblemError> {
        let path: Vec<&str> = self.key.split('.').collect();
        let mut table = doc;
        for (depth, name) in path[..path.len() - 1].iter().enumerate() {
            let entry = table
                .entry(name.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            let toml::Value::Table(t) = entry else {
                return Err(ProblemError::Override {
                    origin: self.origin.clone(),
                    message: format!("`{}` is not a table", path[..=depth].join(".")),
                });
            };
            table = t;
        }
        table.insert(path[path.len() - 1].to_string(), self.value.clone());
        Ok(())
    }
}

/// A physical gear pair's conversion (when the problem has a `[gear]` section).
#[derive(Clone, Debug, PartialEq)]
pub struct Physical {
    pub conversion: Conversion,
}

impl Physical {
    /// `gear.backlash_min_um` in µm and as b, when the pair states it (docs/model.md §11.6).
    pub fn backlash_floor(&self) -> Option<BacklashFloor> {
        let um = self.conversion.backlash_min_um?;
        Some(BacklashFloor {
            um,
            b: self.conversion.scales.b_of_backlash_um(um),
        })
    }
}

/// A fully validated problem.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    /// Name (the file stem), used for the default output directory.
    pub name: String,
    pub model: Model,
    /// The physical pair the model was converted from, if the input was physical.
    pub physical: Option<Physical>,
    pub sweep: SweepConfig,
    /// The `[map]` plane, when its parameter and range are given.
    pub map: Option<MapConfig>,
    /// The `[operating]` band.
    pub operating: Option<Band>,
    /// The `[design]` problem (needs `[operating]`).
    pub design: Option<DesignConfig>,
    /// Time-integration settings (section `[simulate]`).
    pub simulate: SteadySettings,
    /// Where the problem came from, so that checks made after loading name what the user typed.
    pub origin: Origin,
}

/// The file text and overrides a [`Problem`] was built from.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Origin {
    pub file: String,
    pub src: String,
    pub overrides: Vec<Override>,
}

impl Problem {
    /// The `[design]` settings, else the defaults (the safe-range command needs no `[design]`);
    /// either way with the pair's smallest backlash (docs/model.md §11.6).
    pub fn design_settings(&self) -> DesignConfig {
        self.design.clone().unwrap_or_else(|| DesignConfig {
            backlash_floor: self.physical.as_ref().and_then(Physical::backlash_floor),
            ..DesignConfig::defaults()
        })
    }

    /// A backlash range as b for a scan of the design answers (`safe-range --b-range`, a
    /// study's `safe_range.b_range`): ordered, positive, no lower than the pair's minimum and
    /// inside the model's range of b at both ends (docs/model.md §11.6). Errors name `key`.
    pub fn b_range(&self, key: &str, lo: f64, hi: f64) -> Result<(f64, f64), RangeError> {
        crate::check::check_range(key, lo, |v| v > 0.0, "0 < LO < HI")?;
        crate::check::check_ordered(key, lo, hi, true)?;
        self.scan_ends(key, [(lo, lo), (hi, hi)], false)?;
        Ok((lo, hi))
    }

    /// A backlash range in µm, the pair's measure (that of `gear.backlash_um`), as b, with the
    /// checks of [`Self::b_range`] (docs/model.md §11.6). Errors name `key` and the µm typed; a
    /// problem without `[gear]` has no µm to convert.
    pub fn b_range_of_um(&self, key: &str, lo: f64, hi: f64) -> Result<(f64, f64), RangeError> {
        let p = self.physical.as_ref().ok_or_else(|| RangeError {
            key: key.into(),
            value: f64::NAN,
            allowed: "a physical pair (a [gear] section); otherwise give the range as b".into(),
            reason: "backlash in µm needs the pair's conversion".into(),
        })?;
        crate::check::check_range(key, lo, |v| v > 0.0, "LO > 0 µm")?;
        crate::check::check_ordered(key, lo, hi, true)?;
        let s = &p.conversion.scales;
        let (b_lo, b_hi) = (s.b_of_backlash_um(lo), s.b_of_backlash_um(hi));
        self.scan_ends(key, [(lo, b_lo), (hi, b_hi)], true)?;
        Ok((b_lo, b_hi))
    }

    /// The ends of a backlash scan, each as typed and as b (lower first): the lower no lower
    /// than the pair's minimum, both valid values of b. One rule for the ranges in b and in µm.
    fn scan_ends(&self, key: &str, ends: [(f64, f64); 2], in_um: bool) -> Result<(), RangeError> {
        if let Some(f) = self.physical.as_ref().and_then(Physical::backlash_floor) {
            f.check(key, ends[0].0, ends[0].1, in_um)?;
        }
        for (typed, b) in ends {
            self.model
                .with(crate::model::Param::B, b)
                .validate()
                .map_err(|e| RangeError {
                    key: key.into(),
                    value: typed,
                    allowed: if in_um {
                        format!("µm of a valid b ({})", e.allowed)
                    } else {
                        format!("a valid b ({})", e.allowed)
                    },
                    reason: if in_um {
                        format!("b = {} is invalid: {}", crate::check::shown(b), e.reason)
                    } else {
                        format!("b is invalid: {}", e.reason)
                    },
                })?;
        }
        Ok(())
    }

    /// The `[operating]` band, checked to lie inside the swept range (the design commands need
    /// both; docs/model.md §12); an error names the `--set`, flag or file line responsible.
    pub fn band(&self) -> Result<Band, ProblemError> {
        let band = self.operating.ok_or_else(|| ProblemError::Parse {
            file: self.origin.file.clone(),
            message: "no operating band: add an [operating] section with omega_lo and omega_hi \
                      (or rpm_lo and rpm_hi with [gear])"
                .into(),
        })?;
        band.check_inside(&self.sweep).map_err(|e| {
            let o = &self.origin;
            attribute(ProblemError::from(e), &o.src, &o.file, &o.overrides)
        })?;
        Ok(band)
    }
}

/// The 1-based line of `key` (`section.key` or `section.table.key`, possibly with a suffix like
/// ` (pinion x)` or `[2]`) in the TOML source, if it is written there plainly.
pub fn key_line(src: &str, key: &str) -> Option<usize> {
    let key = key.split([' ', '[']).next()?;
    let (section, name) = key.rsplit_once('.')?;
    let mut current = String::new();
    for (i, line) in src.lines().enumerate() {
        let t = line.trim();
        if let Some(rest) = t.strip_prefix('[') {
            current = rest.trim_end_matches(']').trim().to_string();
            continue;
        }
        if current == section {
            if let Some((k, _)) = t.split_once('=') {
                if k.trim() == name {
                    return Some(i + 1);
                }
            }
        }
    }
    None
}

/// Build a problem from TOML source. `file` names the source in messages; `overrides` are
/// applied on top in order (later ones win).
pub fn parse_problem(
    src: &str,
    file: &str,
    name: &str,
    overrides: &[Override],
) -> Result<Problem, ProblemError> {
    // serde writes a float such as 1e308 out in full: messages show it as typed.
    let parse_err = |message: String| ProblemError::Parse {
        file: file.to_string(),
        message: crate::check::serde_message(&message),
    };
    let mut doc: toml::Table = src
        .parse()
        .map_err(|e: toml::de::Error| parse_err(e.to_string().trim_end().to_string()))?;
    // From the source first, so that an error in the file itself carries its line.
    let raw: file::ProblemFile = toml::from_str(src)
        .map_err(|e: toml::de::Error| parse_err(e.to_string().trim_end().to_string()))?;
    let raw = if overrides.is_empty() {
        raw
    } else {
        for o in overrides {
            o.apply(&mut doc)?;
            // Unknown keys and wrong types are attributed to the override that introduced them.
            let _: file::ProblemFile =
                doc.clone()
                    .try_into()
                    .map_err(|e: toml::de::Error| ProblemError::Override {
                        origin: o.origin.clone(),
                        message: crate::check::serde_message(e.message()),
                    })?;
        }
        doc.try_into()
            .map_err(|e: toml::de::Error| parse_err(e.message().to_string()))?
    };
    let mut problem = build::problem(raw, name).map_err(|e| attribute(e, src, file, overrides))?;
    problem.origin = Origin {
        file: file.to_string(),
        src: src.to_string(),
        overrides: overrides.to_vec(),
    };
    Ok(problem)
}

/// Whether `text` contains `word` as a whole word (letters, digits and `_` delimit it).
fn mentions(text: &str, word: &str) -> bool {
    mentions_after(text, word, |c| c.is_alphanumeric() || c == '_')
}

/// Whether `text` names key `key` of `section`: as `section.key`, or bare (not the last part of
/// another section's dotted key: `design.variables.torque_nm` is not `gear`'s `torque_nm`).
fn mentions_key(text: &str, section: &str, key: &str) -> bool {
    mentions(text, &format!("{section}.{key}"))
        || mentions_after(text, key, |c| c.is_alphanumeric() || c == '_' || c == '.')
}

/// `word` in `text`, preceded by no character `joins` accepts and followed by no word character.
fn mentions_after(text: &str, word: &str, joins: impl Fn(char) -> bool) -> bool {
    let is_word = |c: char| c.is_alphanumeric() || c == '_';
    text.match_indices(word).any(|(i, _)| {
        let before = text[..i].chars().next_back();
        let after = text[i + word.len()..].chars().next();
        !before.is_some_and(&joins) && !after.is_some_and(is_word)
    })
}

/// Attribute a build error to the override that set its key (the last one), else to the
/// file's line.
fn attribute(e: ProblemError, src: &str, file: &str, overrides: &[Override]) -> ProblemError {
    let ProblemError::Unattributed(u) = e else {
        return e;
    };
    let (key, message_without_key, message) = match &u {
        Unattributed::Range(r) => (r.key.clone(), r.without_key(), r.to_string()),
        Unattributed::Units(x) => (x.key().to_string(), x.to_string(), x.to_string()),
    };
    let bare = key.split([' ', '[']).next().unwrap_or("").to_string();
    if let Some(o) = overrides.iter().rev().find(|o| o.key == bare) {
        return ProblemError::Override {
            origin: o.origin.clone(),
            message: if o.flag { message_without_key } else { message },
        };
    }
    let line = key_line(src, &key);
    // A check across keys (omega_hi > omega_lo) that an override broke: name the override
    // first, then where the key it conflicts with is.
    let section = bare.rsplit_once('.').map(|(s, _)| s).unwrap_or("");
    // The [gear] conversion derives every value from several keys (R_e from the module and
    // teeth, the model from all of them): any override of [gear] may have caused its error.
    let from_gear = matches!(&u, Unattributed::Units(_));
    let conflicting = overrides.iter().rev().find(|o| {
        mentions(&message, &o.key)
            || (from_gear && o.key.starts_with("gear."))
            || o.key
                .rsplit_once('.')
                .is_some_and(|(s, k)| s == section && mentions_key(&message, s, k))
    });
    if let Some(o) = conflicting {
        return ProblemError::Override {
            origin: o.origin.clone(),
            message: match line {
                Some(l) => format!("{message} — {bare} is set in {file}, line {l}"),
                None if from_gear => format!("{message} — converted from [gear] of {file}"),
                // Not written plainly: inline, or derived from other keys ([gear] load cases).
                None => format!("{message} — {bare} comes from {file}"),
            },
        };
    }
    match u {
        // A check across keys failed on a default the file does not write: the file's line is
        // that of the key it conflicts with (ds_max's default against a written ds_min).
        Unattributed::Range(mut source) if line.is_none() => {
            let written = message
                .split(|c: char| !(c.is_alphanumeric() || c == '_'))
                .filter(|w| !w.is_empty() && !bare.ends_with(&format!(".{w}")))
                .map(|w| format!("{section}.{w}"))
                .find_map(|k| key_line(src, &k).map(|l| (k, l)));
            if let Some((k, _)) = &written {
                source.reason = format!("{} (the default, against {k} of the file)", source.reason);
            }
            ProblemError::Range {
                file: file.to_string(),
                line: written.map(|(_, l)| l),
                source,
            }
        }
        Unattributed::Range(source) => ProblemError::Range {
            file: file.to_string(),
            line,
            source,
        },
        Unattributed::Units(source) => ProblemError::Units {
            file: file.to_string(),
            line,
            source,
        },
    }
}

/// The problem file of a physical pair rewritten in non-dimensional terms (docs/model.md §11):
/// `[gear]` replaced by the equivalent `[model]`, the band in Ω, the design variables and
/// tolerances in model parameters. It loads into the same problem (up to rounding in the last
/// digit). `None` for a problem without `[gear]`.
pub fn equivalent_model_file(src: &str, problem: &Problem) -> Option<String> {
    let phys = problem.physical.as_ref()?;
    let mut doc: toml::Table = src.parse().ok()?;
    doc.remove("gear");
    if let (Some(band), Some(toml::Value::Table(op))) =
        (problem.operating, doc.get_mut("operating"))
    {
        op.clear();
        op.insert("omega_lo".into(), band.omega_lo.into());
        op.insert("omega_hi".into(), band.omega_hi.into());
    }
    if let (Some(d), Some(toml::Value::Table(t))) = (&problem.design, doc.get_mut("design")) {
        let mut vars = toml::Table::new();
        for v in &d.variables {
            vars.insert(
                v.param.name().into(),
                toml::Value::Array(vec![v.lower.into(), v.upper.into()]),
            );
        }
        t.insert("variables".into(), toml::Value::Table(vars));
        let mut tol = toml::Table::new();
        if d.tolerances.b > 0.0 {
            tol.insert("b".into(), d.tolerances.b.into());
        }
        for (p, s) in &d.tolerances.scatter {
            let (key, value) = match s {
                crate::design::Spread::PlusMinus(x) => (p.name().to_string(), (*x).into()),
                crate::design::Spread::Range(a, b) => (
                    p.name().to_string(),
                    toml::Value::Array(vec![(*a).into(), (*b).into()]),
                ),
                crate::design::Spread::Cases(v) => (
                    "load_cases".to_string(),
                    toml::Value::Array(v.iter().map(|x| (*x).into()).collect()),
                ),
            };
            tol.insert(key, value);
        }
        t.insert("tolerances".into(), toml::Value::Table(tol));
    }
    let rest = toml::to_string(&doc).ok()?;
    // Without [gear] the file has no minimum backlash: say what it was where a scan would miss
    // it (b not a design variable, whose bounds carry it otherwise).
    let floor = match (phys.backlash_floor(), problem.design_settings().b_bounds()) {
        (Some(f), None) => format!(
            "# The pair's smallest backlash gear.backlash_min_um = {} µm is b = {:.5}: this file \
             does not carry it (scan from it with `safe-range --b-range`).\n",
            crate::check::shown(f.um),
            f.b
        ),
        _ => String::new(),
    };
    Some(format!(
        "# {} in non-dimensional form, written by `gearopt convert` (docs/model.md §11).\n{floor}{}\n{}",
        problem.name,
        phys.conversion.model_toml(),
        rest
    ))
}

/// Read and parse a problem file with `--set` strings (`section.key=value`) applied.
pub fn load_problem(path: &Path, sets: &[String]) -> Result<Problem, ProblemError> {
    let overrides = sets
        .iter()
        .map(|s| Override::set(s))
        .collect::<Result<Vec<_>, _>>()?;
    load_problem_with(path, &overrides)
}

/// Read and parse a problem file with overrides applied.
pub fn load_problem_with(path: &Path, overrides: &[Override]) -> Result<Problem, ProblemError> {
    let src = std::fs::read_to_string(path).map_err(|e| ProblemError::Io {
        path: path.to_path_buf(),
        source: e,
    })?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "problem".into());
    parse_problem(&src, &path.display().to_string(), &name, overrides)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sets(v: &[&str]) -> Vec<Override> {
        v.iter().map(|s| Override::set(s).unwrap()).collect()
    }

    #[test]
    fn unknown_key_names_key_and_line() {
        let e = parse_problem("[model]\nb = 1.0\nbacklash = 2\n", "p.toml", "p", &[]).unwrap_err();
        let s = e.to_string();
        assert!(s.contains("backlash") && s.contains("line 3"), "{s}");
    }

    #[test]
    fn range_error_names_key_value_line() {
        let e = parse_problem("[model]\n\nb = -1.0\n", "p.toml", "p", &[]).unwrap_err();
        let s = e.to_string();
        assert!(
            s.contains("model.b")
                && s.contains("-1")
                && s.contains("line 3")
                && s.contains("b > 0"),
            "{s}"
        );
    }

    #[test]
    fn override_sets_and_validates() {
        let p =
            parse_problem("[model]\nb = 1.0\n", "p.toml", "p", &sets(&["model.b=0.5"])).unwrap();
        assert_eq!(p.model.b, 0.5);
        let p = parse_problem("", "p.toml", "p", &sets(&["solver.method=broyden"])).unwrap();
        assert_eq!(p.sweep.solver.method, crate::solver::Method::Broyden);
        let e = parse_problem("", "p.toml", "p", &sets(&["model.b=-2"])).unwrap_err();
        assert!(e.to_string().contains("--set model.b=-2"), "{e}");
        let e = parse_problem("", "p.toml", "p", &sets(&["model.bb=2"])).unwrap_err();
        assert!(e.to_string().contains("bb"), "{e}");
    }

    #[test]
    fn flag_errors_name_the_flag_not_the_key() {
        let o = Override::flag(
            "--b-range",
            "0.5,0.2",
            "map.y_range",
            toml::Value::Array(vec![0.5.into(), 0.2.into()]),
        );
        let src = "[map]\nparam = \"b\"\n";
        let e = parse_problem(src, "p.toml", "p", &[o])
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("--b-range 0.5,0.2: "), "{e}");
        assert!(!e.contains("map.y_range"), "{e}");
    }

    #[test]
    fn fixed_length_lists_are_checked() {
        let e = parse_problem(
            "[model]\nsupport_k_pinion = [1.0, 2.0, 3.0, 4.0]\n",
            "p.toml",
            "p",
            &[],
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("model.support_k_pinion") && e.contains("line 2") && e.contains("3 values"),
            "{e}"
        );
    }

    #[test]
    fn map_keys_are_checked_without_a_map() {
        let e = parse_problem(
            "[map]\nextra_amplitude_factors = [-1.0]\n",
            "p.toml",
            "p",
            &[],
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("map.extra_amplitude_factors"), "{e}");
    }

    #[test]
    fn stiffness_must_stay_positive() {
        let e = parse_problem("[model]\nalpha = 1.2\n", "p.toml", "p", &[]).unwrap_err();
        assert!(e.to_string().contains("model.alpha"), "{e}");
    }

    #[test]
    fn model_and_gear_together_are_rejected() {
        let e = parse_problem("[model]\nb = 1.0\n[gear]\nz1 = 10\n", "p.toml", "p", &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("[model]") && e.contains("[gear]"), "{e}");
    }
}
