//! Batch design trade studies (`gearopt study`): a base problem, cases given as a grid
//! (cartesian product of value lists per key) and/or a list, and the analyses run on every
//! case — `sweep` metrics, `safe_range` and `optimise`, decided by the same code, the same
//! deciding form and the same definition of safe as the single commands (docs/model.md §12).
//!
//! * [`Study::parse`]: the study file, every case's problem built and validated before anything
//!   runs (a bad value names the case and the key);
//! * [`run`]: the analyses of one case ([`run::run_case`]), the runner over a shard of the cases
//!   in parallel ([`run::run_cases`]), each result handed to a sink as soon as it is done;
//! * [`outcome`]: the table's columns, the non-dominated cases and the study summary.
//!
//! A case is identified by a stable id derived from its values and the study's settings, not
//! its position, so that an interrupted study resumes where it stopped and shards of a cluster
//! job array merge without coordination.

pub mod outcome;
pub mod run;

use crate::config::{parse_problem, Override, Problem, ProblemError};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The analyses a study can run on each case.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Analysis {
    /// One frequency sweep: folds, jumps, peak, impact intervals, the band's state and margins.
    Sweep,
    /// Safe and robust backlash ranges and the recommended backlash at the case's load.
    SafeRange,
    /// The whole design optimisation.
    Optimise,
}

impl Analysis {
    /// The analysis as study files and records name it.
    pub fn name(self) -> &'static str {
        match self {
            Analysis::Sweep => "sweep",
            Analysis::SafeRange => "safe_range",
            Analysis::Optimise => "optimise",
        }
    }
}

/// Options of the safe-range analysis (`[safe_range]` of a study file).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SafeRangeOptions {
    /// Backlash range scanned [default: the design bounds of b, else 0.1, 2.0 from no lower than
    /// gear.backlash_min_um]; not below that minimum.
    pub b_range: Option<[f64; 2]>,
    /// The same range in µm, the measure of gear.backlash_um, converted per case (a physical
    /// base only; instead of `b_range`).
    pub backlash_um: Option<[f64; 2]>,
    /// Scan points and bisection tolerance [default: design.safe_grid, design.safe_tol].
    pub grid: Option<usize>,
    pub tol: Option<f64>,
}

impl SafeRangeOptions {
    /// The options' text in the settings hash: without `backlash_um` when it is not given, as
    /// before it existed, so that a study's case ids (and a resumed run's records) stay theirs.
    fn hashed_text(&self) -> String {
        match self.backlash_um {
            None => format!(
                "SafeRangeOptions {{ b_range: {:?}, grid: {:?}, tol: {:?} }}",
                self.b_range, self.grid, self.tol
            ),
            Some(_) => format!("{self:?}"),
        }
    }
}

/// Options of the optimise analysis (`[optimise]`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OptimiseOptions {
    /// Seed of the search [default: design.seed].
    pub seed: Option<u64>,
}

/// What the study's report shows (`[report]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReportOptions {
    /// The metric the table is sorted by (best first) and the grid picture shows.
    pub metric: String,
    /// Two varied keys: the axes of the grid picture [default: the first two varied keys].
    pub grid: Option<[String; 2]>,
    /// Two metrics: the axes of the trade-off scatter, non-dominated cases marked.
    pub scatter: Option<[String; 2]>,
    /// Cases listed as the best in the report.
    pub best: usize,
}

impl Default for ReportOptions {
    fn default() -> Self {
        ReportOptions {
            metric: String::new(),
            grid: None,
            scatter: None,
            best: 5,
        }
    }
}

/// `[study]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct StudySection {
    name: Option<String>,
    /// The base problem, a path relative to the study file (or `[base]` inline).
    base: Option<String>,
    analyses: Vec<Analysis>,
    /// `--set` strings applied to the base problem for every case.
    set: Vec<String>,
}

/// The study file.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StudyFile {
    #[serde(default)]
    study: StudySection,
    base: Option<toml::Table>,
    #[serde(default)]
    grid: toml::Table,
    #[serde(default)]
    cases: Vec<toml::Table>,
    #[serde(default)]
    safe_range: SafeRangeOptions,
    #[serde(default)]
    optimise: OptimiseOptions,
    #[serde(default)]
    report: ReportOptions,
}

/// One case: its position, its stable id, the values of the varied keys, its problem.
#[derive(Clone, Debug)]
pub struct Case {
    pub index: usize,
    pub id: String,
    pub values: Vec<(String, toml::Value)>,
    pub problem: Problem,
}

impl Case {
    /// `model.fe = 0.1, model.alpha = 0.2`.
    pub fn describe(&self) -> String {
        self.values
            .iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// A validated study.
#[derive(Clone, Debug)]
pub struct Study {
    pub name: String,
    /// The study file (absolute when read from disk).
    pub file: PathBuf,
    pub analyses: Vec<Analysis>,
    /// The varied keys, in column order.
    pub keys: Vec<String>,
    pub cases: Vec<Case>,
    pub safe_range: SafeRangeOptions,
    pub optimise: OptimiseOptions,
    pub report: ReportOptions,
    /// Hash of everything that determines a case's result besides its values.
    pub settings_hash: String,
    /// Hash of the study file and the base problem's text: a changed study is detected.
    pub fingerprint: String,
    /// The value of each varied key in the base problem with the study's `set` applied, for
    /// cases that do not set it (absent where neither does: the key's default applies).
    pub base_values: BTreeMap<String, serde_json::Value>,
}

/// The values of `keys` in the base problem's text with `sets` applied (later sets win).
fn base_values(
    base_src: &str,
    sets: &[Override],
    keys: &[String],
) -> BTreeMap<String, serde_json::Value> {
    let table: toml::Table = toml::from_str(base_src).unwrap_or_default();
    keys.iter()
        .filter_map(|k| {
            let set = sets.iter().rev().find(|o| &o.key == k).map(|o| &o.value);
            let in_base = || {
                let mut parts = k.split('.');
                let first = table.get(parts.next()?)?;
                parts.try_fold(first, |v, p| v.get(p))
            };
            let v = set.or_else(in_base)?;
            Some((k.clone(), serde_json::to_value(v).ok()?))
        })
        .collect()
}

impl Study {
    /// The value of `key` for a case with `values`: its own, else the base problem's.
    pub fn value_of<'a>(
        &'a self,
        values: &'a [(String, serde_json::Value)],
        key: &str,
    ) -> Option<&'a serde_json::Value> {
        values
            .iter()
            .find(|(x, _)| x == key)
            .map(|(_, v)| v)
            .or_else(|| self.base_values.get(key))
    }
}

/// A study-file error, naming the file, the key or the case.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{file}: {message}")]
    Invalid { file: String, message: String },
    #[error("{file}: case {index} ({values}): {source}")]
    Case {
        file: String,
        index: usize,
        values: String,
        source: Box<ProblemError>,
    },
}

/// FNV-1a (64 bit): a stable hash of text, the same on every platform and run.
pub fn stable_hash(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The leaves of a table as dotted keys (`[grid.model] fe = …` and `"model.fe" = …` alike).
fn leaves(prefix: &str, t: &toml::Table, out: &mut Vec<(String, toml::Value)>) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(inner) if !key.starts_with("design.tolerances") => {
                leaves(&key, inner, out)
            }
            _ => out.push((key, v.clone())),
        }
    }
}

/// The cartesian product of the grid's value lists (the first key varies slowest).
fn grid_cases(grid: &[(String, Vec<toml::Value>)]) -> Vec<Vec<(String, toml::Value)>> {
    let mut out: Vec<Vec<(String, toml::Value)>> = vec![Vec::new()];
    for (k, values) in grid {
        out = out
            .into_iter()
            .flat_map(|c| {
                values.iter().map(move |v| {
                    let mut c = c.clone();
                    c.push((k.clone(), v.clone()));
                    c
                })
            })
            .collect();
    }
    if grid.is_empty() {
        out.clear();
    }
    out
}

/// The most cases a study may have (each is at least one sweep).
pub const MAX_CASES: usize = 100_000;

impl Study {
    /// Read a study file; the base problem path is relative to it.
    pub fn load(path: &Path) -> Result<Study, StudyError> {
        let src = std::fs::read_to_string(path).map_err(|e| StudyError::Io {
            path: path.to_path_buf(),
            source: e,
        })?;
        let abs = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
        Study::parse(&src, &abs)
    }

    /// Parse and validate a study given as text (`file` locates the base problem).
    pub fn parse(src: &str, file: &Path) -> Result<Study, StudyError> {
        let fname = file.display().to_string();
        let invalid = |message: String| StudyError::Invalid {
            file: fname.clone(),
            message,
        };
        let f: StudyFile = toml::from_str(src)
            .map_err(|e| invalid(crate::check::serde_message(e.to_string().trim())))?;
        let (base_src, base_file) = match (&f.study.base, &f.base) {
            (Some(rel), None) => {
                let p = file.parent().unwrap_or(Path::new(".")).join(rel);
                let s = std::fs::read_to_string(&p).map_err(|e| {
                    invalid(format!(
                        "study.base = \"{rel}\": cannot read {}: {e}",
                        p.display()
                    ))
                })?;
                (s, p.display().to_string())
            }
            (None, Some(t)) => (
                toml::to_string(t).map_err(|e| invalid(e.to_string()))?,
                fname.clone(),
            ),
            _ => {
                return Err(invalid(
                    "exactly one of study.base (a problem file) and [base] (inline sections)"
                        .into(),
                ))
            }
        };
        if f.study.analyses.is_empty() {
            return Err(invalid(
                "study.analyses: at least one of \"sweep\", \"safe_range\", \"optimise\"".into(),
            ));
        }
        let mut analyses = f.study.analyses.clone();
        analyses.sort();
        analyses.dedup();
        let case_values = Self::case_values(&f, &invalid)?;
        let keys: Vec<String> = {
            let mut k: Vec<String> = Vec::new();
            for c in &case_values {
                for (key, _) in c {
                    if !k.contains(key) {
                        k.push(key.clone());
                    }
                }
            }
            k
        };
        let settings = format!(
            "{base_src}\u{1}{:?}\u{1}{analyses:?}\u{1}{}\u{1}{:?}",
            f.study.set,
            f.safe_range.hashed_text(),
            f.optimise
        );
        let settings_hash = stable_hash(&settings);
        let sets = f
            .study
            .set
            .iter()
            .map(|s| Override::set(s))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| invalid(format!("study.set: {e}")))?;
        let name = f.study.name.clone().unwrap_or_else(|| {
            file.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "study".into())
        });
        let cases = Self::build_cases(
            &case_values,
            &sets,
            &base_src,
            &base_file,
            &settings_hash,
            &fname,
        )?;
        let base_values = base_values(&base_src, &sets, &keys);
        let study = Study {
            base_values,
            name,
            file: file.to_path_buf(),
            analyses,
            keys,
            cases,
            safe_range: f.safe_range.clone(),
            optimise: f.optimise.clone(),
            report: f.report.clone(),
            settings_hash,
            fingerprint: stable_hash(&format!("{src}\u{1}{base_src}")),
        };
        study.check_options().map_err(invalid)?;
        Ok(study)
    }

    /// The values of every case: the grid's product, then the listed cases.
    fn case_values(
        f: &StudyFile,
        invalid: &dyn Fn(String) -> StudyError,
    ) -> Result<Vec<Vec<(String, toml::Value)>>, StudyError> {
        let mut grid_leaves = Vec::new();
        leaves("", &f.grid, &mut grid_leaves);
        let mut grid = Vec::new();
        let mut total: usize = 1;
        for (k, v) in grid_leaves {
            let toml::Value::Array(values) = v else {
                return Err(invalid(format!(
                    "grid.{k}: a list of values, e.g. [0.1, 0.2]"
                )));
            };
            if values.is_empty() {
                return Err(invalid(format!("grid.{k}: an empty list")));
            }
            total = total.saturating_mul(values.len());
            grid.push((k, values));
        }
        let mut all = grid_cases(&grid);
        for (i, c) in f.cases.iter().enumerate() {
            let mut v = Vec::new();
            leaves("", c, &mut v);
            if v.is_empty() {
                return Err(invalid(format!("cases[{i}]: no key")));
            }
            all.push(v);
        }
        if all.is_empty() {
            return Err(invalid(
                "no case: give [grid] value lists and/or [[cases]]".into(),
            ));
        }
        if total > MAX_CASES || all.len() > MAX_CASES {
            return Err(invalid(format!(
                "{} cases: at most {MAX_CASES}",
                total.max(all.len())
            )));
        }
        Ok(all)
    }

    /// Every case's problem, validated with the same rules as a problem file and `--set`.
    fn build_cases(
        values: &[Vec<(String, toml::Value)>],
        sets: &[Override],
        base_src: &str,
        base_file: &str,
        settings_hash: &str,
        fname: &str,
    ) -> Result<Vec<Case>, StudyError> {
        let mut cases = Vec::with_capacity(values.len());
        let mut ids = BTreeMap::new();
        for (index, v) in values.iter().enumerate() {
            let mut ov = sets.to_vec();
            ov.extend(v.iter().map(|(k, x)| Override {
                key: k.clone(),
                value: x.clone(),
                origin: "value from the study".into(),
                flag: false,
            }));
            let describe = v
                .iter()
                .map(|(k, x)| format!("{k} = {x}"))
                .collect::<Vec<_>>()
                .join(", ");
            let problem = parse_problem(base_src, base_file, &format!("case-{index}"), &ov)
                .map_err(|e| StudyError::Case {
                    file: fname.to_string(),
                    index,
                    values: describe.clone(),
                    source: Box::new(e),
                })?;
            let mut canon: Vec<String> = v.iter().map(|(k, x)| format!("{k}={x}")).collect();
            canon.sort();
            let id = format!(
                "c{}",
                stable_hash(&format!("{settings_hash}\u{1}{}", canon.join("\u{1}")))
            );
            if let Some(prev) = ids.insert(id.clone(), index) {
                return Err(StudyError::Invalid {
                    file: fname.to_string(),
                    message: format!("cases {prev} and {index} are the same case ({describe})"),
                });
            }
            cases.push(Case {
                index,
                id,
                values: v.clone(),
                problem,
            });
        }
        Ok(cases)
    }

    /// The analyses' and the report's options against what the cases have.
    fn check_options(&self) -> Result<(), String> {
        let needs_band = self.analyses.iter().any(|a| *a != Analysis::Sweep);
        for c in &self.cases {
            if needs_band && c.problem.operating.is_none() {
                return Err(format!(
                    "case {} ({}): safe_range and optimise need an [operating] band",
                    c.index,
                    c.describe()
                ));
            }
            if self.analyses.contains(&Analysis::Optimise) && c.problem.design.is_none() {
                return Err(format!(
                    "case {}: optimise needs a [design] section",
                    c.index
                ));
            }
        }
        if let Some([lo, hi]) = self.safe_range.b_range {
            for c in &self.cases {
                c.problem
                    .b_range("safe_range.b_range", lo, hi)
                    .map_err(|e| format!("case {} ({}): {e}", c.index, c.describe()))?;
            }
        }
        if let Some([lo, hi]) = self.safe_range.backlash_um {
            if self.safe_range.b_range.is_some() {
                return Err("safe_range: give b_range or backlash_um, not both".into());
            }
            for c in &self.cases {
                c.problem
                    .b_range_of_um("safe_range.backlash_um", lo, hi)
                    .map_err(|e| format!("case {} ({}): {e}", c.index, c.describe()))?;
            }
        }
        if let Some(g) = self.safe_range.grid {
            if !(3..=10_001).contains(&g) {
                return Err(format!("safe_range.grid = {g}: 3 ..= 10001"));
            }
        }
        if let Some(t) = self.safe_range.tol {
            if !(t.is_finite() && t >= 1e-12) {
                return Err(format!("safe_range.tol = {t}: a number >= 1e-12"));
            }
        }
        let metrics = outcome::metric_names(&self.analyses);
        let known = |m: &str| metrics.contains(&m);
        if !self.report.metric.is_empty() && !known(&self.report.metric) {
            return Err(format!(
                "report.metric = \"{}\": one of {}",
                self.report.metric,
                metrics.join(", ")
            ));
        }
        if let Some(s) = &self.report.scatter {
            for m in s {
                if !known(m) {
                    return Err(format!(
                        "report.scatter: \"{m}\" is not one of {}",
                        metrics.join(", ")
                    ));
                }
            }
        }
        if let Some(g) = &self.report.grid {
            for k in g {
                if !self.keys.contains(k) {
                    return Err(format!(
                        "report.grid: \"{k}\" is not a varied key ({})",
                        self.keys.join(", ")
                    ));
                }
            }
        }
        Ok(())
    }

    /// The cases of shard k of n (1-based): every n-th case from the (k−1)-th, in case order.
    pub fn shard(&self, k: usize, n: usize) -> Vec<&Case> {
        self.cases.iter().filter(|c| c.index % n == k - 1).collect()
    }
}

/// A shard `K/N` (1 ≤ K ≤ N), parsed from the command line or a Slurm array task.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub k: usize,
    pub n: usize,
}

impl Shard {
    /// Parse `K/N`.
    pub fn parse(s: &str) -> Option<Shard> {
        let (k, n) = s.split_once('/')?;
        let (k, n): (usize, usize) = (k.trim().parse().ok()?, n.trim().parse().ok()?);
        (n >= 1 && (1..=n).contains(&k) && n <= MAX_CASES).then_some(Shard { k, n })
    }

    /// The shard of a Slurm array task: `SLURM_ARRAY_TASK_ID` − `SLURM_ARRAY_TASK_MIN` + 1 of
    /// `SLURM_ARRAY_TASK_COUNT` (the variables as given).
    pub fn from_slurm(id: Option<&str>, min: Option<&str>, count: Option<&str>) -> Option<Shard> {
        let id: usize = id?.trim().parse().ok()?;
        let min: usize = min.and_then(|m| m.trim().parse().ok()).unwrap_or(0);
        let n: usize = count?.trim().parse().ok()?;
        let k = id.checked_sub(min)? + 1;
        (n >= 1 && k <= n).then_some(Shard { k, n })
    }

    /// The shard's output folder inside a study folder.
    pub fn folder(&self) -> String {
        format!("shard-{}-of-{}", self.k, self.n)
    }
}

#[cfg(test)]
mod tests {
    use super::SafeRangeOptions;

    /// Without `backlash_um` the hashed text is the derived text of the options before the
    /// field existed (b_range, grid, tol), so case ids do not change; with it, it is hashed.
    #[test]
    fn the_hashed_options_keep_their_text_without_backlash_um() {
        let mut o = SafeRangeOptions {
            b_range: Some([0.1, 2.0]),
            grid: Some(21),
            ..Default::default()
        };
        let derived = format!("{o:?}").replace(", backlash_um: None", "");
        assert_eq!(o.hashed_text(), derived);
        assert_eq!(
            derived,
            "SafeRangeOptions { b_range: Some([0.1, 2.0]), grid: Some(21), tol: None }"
        );
        o.backlash_um = Some([80.0, 150.0]);
        assert!(o.hashed_text().contains("backlash_um: Some([80.0, 150.0])"));
    }
}
