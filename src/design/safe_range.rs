//! Safe backlash ranges (docs/model.md §12): every interval of b, inside the design bounds, in
//! which the design is safe in every scenario — found by a parallel scan and bisection of the
//! boundaries with the deciding form, scenario by scenario inside the set that is still safe —
//! and the robust ranges: the nominal b whose whole tolerance band ±δb stays in that set.

use super::safety::Constraint;
use super::scenarios::Scenario;
use super::{Judge, Judged};
use crate::grid::linspace;
use crate::hbm::Form;
use crate::model::{Model, Param};
use rayon::prelude::*;
use serde::Serialize;

/// Where an end of the scanned backlash range comes from (docs/model.md §12).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Bound {
    /// A bound of design variable b.
    DesignVariable,
    /// The pair's smallest backlash, `gear.backlash_min_um` (docs/model.md §11.6).
    MinimumBacklash,
    /// The end of a scan given or by default (b is not a design variable).
    Scan,
}

/// What bounds a safe interval at one end.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum End {
    /// The end of the scanned range (`by` says which; the set may extend beyond it).
    DesignBound { b: f64, by: Bound },
    /// Beyond this end the design is unsafe: in `scenario`, at `b_outside` (within the
    /// bisection tolerance), these constraints are violated.
    Unsafe {
        scenario: usize,
        scenario_name: String,
        b_outside: f64,
        constraints: Vec<Constraint>,
        why: String,
    },
}

impl End {
    pub fn is_design_bound(&self) -> bool {
        matches!(self, End::DesignBound { .. })
    }

    /// "design bound b = 0.10000" (or "minimum backlash …", "end of the scan …") /
    /// "fold_margin_min (…) in scenario nominal at b = 0.25000":
    /// text for people, b to five decimals (a bound converted from µm is not exactly 0.1).
    pub fn describe(&self) -> String {
        match self {
            End::DesignBound { b, by } => match by {
                Bound::DesignVariable => format!("design bound b = {b:.5}"),
                Bound::MinimumBacklash => {
                    format!("minimum backlash b = {b:.5} (gear.backlash_min_um)")
                }
                Bound::Scan => format!("end of the scan b = {b:.5}"),
            },
            End::Unsafe {
                scenario_name,
                b_outside,
                why,
                ..
            } => format!("{why} in scenario {scenario_name} at b = {b_outside:.5}"),
        }
    }
}

/// An interval of b safe in every scenario checked.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SafeInterval {
    pub lo: f64,
    pub hi: f64,
    pub lo_end: End,
    pub hi_end: End,
    /// Smallest margins and largest peak over every evaluation inside the interval.
    pub min_contact_margin: f64,
    pub min_fold_margin: f64,
    pub max_peak_amp: f64,
}

impl SafeInterval {
    pub fn width(&self) -> f64 {
        self.hi - self.lo
    }

    /// Fold the metrics of an evaluation inside the interval into its extremes.
    fn include(&mut self, j: &Judged) {
        self.min_contact_margin = self.min_contact_margin.min(j.metrics.contact_margin);
        self.min_fold_margin = self.min_fold_margin.min(j.metrics.fold_margin);
        self.max_peak_amp = self.max_peak_amp.max(j.metrics.peak_amp);
    }
}

/// A robust interval: nominal b whose tolerance band [b − δb, b + δb] lies in a safe interval
/// (the safe interval `safe` of [`SafeRanges::safe`] shrunk by δb at both ends).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RobustInterval {
    pub lo: f64,
    pub hi: f64,
    /// Index into [`SafeRanges::safe`].
    pub safe: usize,
}

/// One evaluated b of the nominal scenario's scan (for the pictures).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScanPoint {
    pub b: f64,
    pub safe: bool,
    pub constraints: Vec<Constraint>,
}

/// The safe and robust backlash ranges of one design.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SafeRanges {
    /// The form that decided every number here.
    pub decided_by: Form,
    pub range: (f64, f64),
    pub grid: usize,
    pub grid_spacing: f64,
    pub tol: f64,
    pub scenarios: Vec<Scenario>,
    /// Safe in every scenario.
    pub safe: Vec<SafeInterval>,
    pub b_tolerance: f64,
    pub robust: Vec<RobustInterval>,
    /// The nominal scenario's scan.
    pub scan: Vec<ScanPoint>,
    /// Sweeps run.
    pub evaluations: usize,
    /// Evaluations that failed: counted unsafe.
    pub failures: Vec<Failure>,
    /// Evaluations whose AFT continuation stalled on the configured time grid and that were
    /// decided on a finer one (docs/model.md §4.5), by scenario and b.
    pub refined: Vec<Refined>,
    /// When no b is safe: the scenario in which the last safe b were lost, and the constraints
    /// violated at its evaluations (with how many evaluations violated each).
    pub emptied_by: Option<Emptied>,
}

/// An evaluation decided on a finer AFT time grid after a stall.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Refined {
    pub b: f64,
    pub scenario: String,
    /// Where the continuation stalled on the configured grid, and that grid's samples.
    pub stalled_at: f64,
    pub samples: usize,
}

/// An evaluation that failed (its sweep), counted unsafe.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Failure {
    pub b: f64,
    pub scenario: String,
    pub error: String,
}

/// The part of a set that stays safe in one more scenario, with what it cost.
struct Restricted {
    set: Vec<SafeInterval>,
    evaluations: usize,
    failures: Vec<Failure>,
    scan: Vec<ScanPoint>,
}

/// The scenario that left no safe backlash, and why.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Emptied {
    pub scenario: usize,
    pub scenario_name: String,
    pub constraints: Vec<(Constraint, usize)>,
    pub failed: usize,
}

impl SafeRanges {
    /// The robust interval of largest width.
    pub fn widest_robust(&self) -> Option<&RobustInterval> {
        self.robust.iter().max_by(|a, b| {
            (a.hi - a.lo)
                .total_cmp(&(b.hi - b.lo))
                .then(b.lo.total_cmp(&a.lo))
        })
    }
}

/// The judge, the design and the deciding form of a safe-range computation.
pub struct RangeProblem<'a> {
    pub judge: &'a Judge,
    pub model: &'a Model,
    pub form: Form,
    pub scenarios: Vec<Scenario>,
    pub range: (f64, f64),
    /// Where the two ends of `range` come from.
    pub bounds: (Bound, Bound),
    pub grid: usize,
    pub tol: f64,
    pub b_tolerance: f64,
    /// The evaluations refined so far (filled by [`RangeProblem::solve`]; evaluations run in
    /// parallel, hence the lock).
    pub refined: std::sync::Mutex<Vec<Refined>>,
}

/// One evaluation of b in a scenario: the judgement, or the error (unsafe).
type Eval = Result<Judged, String>;

impl RangeProblem<'_> {
    fn eval(&self, scenario: usize, b: f64) -> Eval {
        let m = self.scenarios[scenario].apply(&self.model.with(Param::B, b));
        let j = self.judge.judge(&m, self.form).map_err(|e| e.to_string())?;
        if let Some(r) = j.metrics.refined_samples {
            if let Ok(mut v) = self.refined.lock() {
                v.push(Refined {
                    b,
                    scenario: self.scenarios[scenario].name.clone(),
                    stalled_at: r.stalled_at,
                    samples: r.samples,
                });
            }
        }
        Ok(j)
    }

    /// The safe and robust ranges.
    pub fn solve(&self) -> SafeRanges {
        let grid_points = linspace(self.range, self.grid);
        let mut set = vec![SafeInterval {
            lo: self.range.0,
            hi: self.range.1,
            lo_end: End::DesignBound {
                b: self.range.0,
                by: self.bounds.0,
            },
            hi_end: End::DesignBound {
                b: self.range.1,
                by: self.bounds.1,
            },
            min_contact_margin: f64::INFINITY,
            min_fold_margin: f64::INFINITY,
            max_peak_amp: f64::NEG_INFINITY,
        }];
        let mut evaluations = 0;
        let mut failures = Vec::new();
        let mut scan = Vec::new();
        let mut emptied_by = None;
        for k in 0..self.scenarios.len() {
            let r = self.restrict(k, &set, &grid_points);
            evaluations += r.evaluations;
            failures.extend(r.failures);
            if r.set.is_empty() {
                emptied_by = Some(self.emptied(k, &r.scan));
            }
            if k == 0 {
                scan = r.scan;
            }
            set = r.set;
            if set.is_empty() {
                break;
            }
        }
        let db = self.b_tolerance;
        let robust = set
            .iter()
            .enumerate()
            .filter(|(_, s)| s.width() >= 2.0 * db)
            .map(|(i, s)| RobustInterval {
                lo: s.lo + db,
                hi: s.hi - db,
                safe: i,
            })
            .collect();
        SafeRanges {
            decided_by: self.form,
            range: self.range,
            grid: self.grid,
            grid_spacing: (self.range.1 - self.range.0) / (self.grid - 1) as f64,
            tol: self.tol,
            scenarios: self.scenarios.clone(),
            safe: set,
            b_tolerance: db,
            robust,
            scan,
            evaluations,
            failures,
            refined: self.refined_in_order(),
            emptied_by,
        }
    }

    /// The refined evaluations in a deterministic order (they were recorded as the parallel
    /// evaluations finished), each once.
    fn refined_in_order(&self) -> Vec<Refined> {
        let mut v = self.refined.lock().map(|v| v.clone()).unwrap_or_default();
        v.sort_by(|a, b| a.scenario.cmp(&b.scenario).then(a.b.total_cmp(&b.b)));
        v.dedup_by(|a, b| a.scenario == b.scenario && a.b == b.b);
        v
    }

    /// Why scenario k left nothing: the constraints its scan points violated.
    fn emptied(&self, k: usize, points: &[ScanPoint]) -> Emptied {
        let mut counts: std::collections::BTreeMap<Constraint, usize> = Default::default();
        let mut failed = 0;
        for p in points {
            if p.constraints.is_empty() && !p.safe {
                failed += 1;
            }
            for c in &p.constraints {
                *counts.entry(*c).or_insert(0) += 1;
            }
        }
        let mut constraints: Vec<(Constraint, usize)> = counts.into_iter().collect();
        constraints.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        Emptied {
            scenario: k,
            scenario_name: self.scenarios[k].name.clone(),
            constraints,
            failed,
        }
    }

    /// The part of `set` that is also safe in scenario k: every interval scanned at its ends
    /// and the grid points inside, boundaries bisected.
    fn restrict(&self, k: usize, set: &[SafeInterval], grid: &[f64]) -> Restricted {
        // The b values of each interval: its ends and the grid points strictly inside.
        let per: Vec<Vec<f64>> = set
            .iter()
            .map(|s| {
                let mut v = vec![s.lo];
                v.extend(grid.iter().copied().filter(|&g| g > s.lo && g < s.hi));
                if s.hi > s.lo {
                    v.push(s.hi);
                }
                v
            })
            .collect();
        let jobs: Vec<(usize, f64)> = per
            .iter()
            .enumerate()
            .flat_map(|(i, v)| v.iter().map(move |&b| (i, b)))
            .collect();
        let evals: Vec<Eval> = jobs.par_iter().map(|&(_, b)| self.eval(k, b)).collect();
        let mut count = evals.len();
        let name = &self.scenarios[k].name;
        let mut failures: Vec<Failure> = jobs
            .iter()
            .zip(&evals)
            .filter_map(|((_, b), e)| {
                e.as_ref().err().map(|e| Failure {
                    b: *b,
                    scenario: name.clone(),
                    error: e.clone(),
                })
            })
            .collect();
        let scan = jobs
            .iter()
            .zip(&evals)
            .map(|((_, b), e)| ScanPoint {
                b: *b,
                safe: is_safe(e),
                constraints: e
                    .as_ref()
                    .map(|j| j.verdict.constraints())
                    .unwrap_or_default(),
            })
            .collect();
        // Runs of safe points per interval, each end either inherited or bisected.
        let mut runs = Vec::new();
        let mut offset = 0;
        for (i, v) in per.iter().enumerate() {
            let ev = &evals[offset..offset + v.len()];
            offset += v.len();
            let mut j = 0;
            while j < v.len() {
                if !is_safe(&ev[j]) {
                    j += 1;
                    continue;
                }
                let j0 = j;
                while j + 1 < v.len() && is_safe(&ev[j + 1]) {
                    j += 1;
                }
                runs.push((i, j0, j));
                j += 1;
            }
        }
        let results: Vec<Restricted> = runs
            .par_iter()
            .map(|&(i, j0, j1)| {
                let (v, first) = (&per[i], per[..i].iter().map(Vec::len).sum::<usize>());
                let ev = &evals[first..first + v.len()];
                self.interval(k, &set[i], v, ev, j0, j1)
            })
            .collect();
        let mut next = Vec::new();
        for r in results {
            count += r.evaluations;
            failures.extend(r.failures);
            next.extend(r.set);
        }
        Restricted {
            set: next,
            evaluations: count,
            failures,
            scan,
        }
    }

    /// The safe interval of scenario k made by the run j0..=j1 of safe points of `v` inside
    /// the interval `parent` of the previous set.
    fn interval(
        &self,
        k: usize,
        parent: &SafeInterval,
        v: &[f64],
        ev: &[Eval],
        j0: usize,
        j1: usize,
    ) -> Restricted {
        let mut count = 0;
        let mut failures = Vec::new();
        let mut bound = |safe_b: f64, unsafe_b: f64, unsafe_eval: &Eval| {
            let (b, inside, outside, n) = self.bisect(k, safe_b, unsafe_b, unsafe_eval);
            count += n;
            if let Err(e) = &outside.1 {
                failures.push(Failure {
                    b: outside.0,
                    scenario: self.scenarios[k].name.clone(),
                    error: e.clone(),
                });
            }
            (b, inside, self.unsafe_end(k, &outside))
        };
        let (lo, lo_end, lo_inside) = if j0 == 0 {
            (parent.lo, parent.lo_end.clone(), None)
        } else {
            let (b, inside, end) = bound(v[j0], v[j0 - 1], &ev[j0 - 1]);
            (b, end, inside)
        };
        let (hi, hi_end, hi_inside) = if j1 == v.len() - 1 {
            (parent.hi, parent.hi_end.clone(), None)
        } else {
            let (b, inside, end) = bound(v[j1], v[j1 + 1], &ev[j1 + 1]);
            (b, end, inside)
        };
        let mut s = SafeInterval {
            lo: lo.min(hi),
            hi: lo.max(hi),
            lo_end,
            hi_end,
            ..parent.clone()
        };
        let inside = ev[j0..=j1]
            .iter()
            .chain(lo_inside.iter())
            .chain(hi_inside.iter());
        for j in inside.flatten() {
            s.include(j);
        }
        Restricted {
            set: vec![s],
            evaluations: count,
            failures,
            scan: Vec::new(),
        }
    }

    /// The end bounded by the unsafe evaluation `outside` of scenario k.
    fn unsafe_end(&self, k: usize, outside: &(f64, Eval)) -> End {
        let (constraints, why) = match &outside.1 {
            Ok(j) => (
                j.verdict.constraints(),
                j.verdict.describe(&self.judge.band, &j.metrics),
            ),
            Err(e) => (Vec::new(), format!("the sweep failed ({e})")),
        };
        End::Unsafe {
            scenario: k,
            scenario_name: self.scenarios[k].name.clone(),
            b_outside: outside.0,
            constraints,
            why,
        }
    }

    /// Bisection of the boundary between the safe `a` and the unsafe `c` to `tol`, two points
    /// per step (the bracket shrinks threefold; both cores busy). Returns the safe end of the
    /// final bracket, the evaluation there (if one was made), the unsafe end with its
    /// evaluation, and the number of evaluations.
    fn bisect(
        &self,
        k: usize,
        a: f64,
        c: f64,
        at_c: &Eval,
    ) -> (f64, Option<Eval>, (f64, Eval), usize) {
        let (mut a, mut c) = (a, c);
        let (mut inside, mut outside) = (None, at_c.clone());
        let mut n = 0;
        // Capped: a tolerance below the float spacing must not loop forever.
        for _ in 0..100 {
            if (c - a).abs() <= self.tol {
                break;
            }
            let (p, q) = (a + (c - a) / 3.0, a + 2.0 * (c - a) / 3.0);
            if p == a || q == c {
                break;
            }
            let (ep, eq) = rayon::join(|| self.eval(k, p), || self.eval(k, q));
            n += 2;
            // The boundary nearest the safe end: the first unsafe point from a.
            if !is_safe(&ep) {
                c = p;
                outside = ep;
            } else if !is_safe(&eq) {
                (a, c) = (p, q);
                inside = Some(ep);
                outside = eq;
            } else {
                a = q;
                inside = Some(eq);
            }
        }
        (a, inside, (c, outside), n)
    }
}

fn is_safe(e: &Eval) -> bool {
    e.as_ref().is_ok_and(|j| j.verdict.safe)
}
