//! Parameter solution domain structure (docs/model.md §6–7): the state `n/I` of every point of a
//! plane Ω × p.
//!
//! One continuation in Ω per value of p (a *row*) gives every solution on the connected branch at
//! every Ω of that row. Extra starts at a few Ω per row look for solutions off that branch
//! (isolas); those found are continued and deduplicated. A grid point's state counts the stable
//! solutions at its Ω on all branches of its row, with their impact indices. State changes along
//! a row happen at events located on the branches themselves (folds, grazing, bifurcations), so
//! the boundaries are exact per row, not only to grid resolution. Rows run in parallel; the
//! result does not depend on the number of threads.

use crate::continuation::solve_at;
use crate::hbm::Hbm;
use crate::impact::{Impact, State};
use crate::model::{Model, Param, RangeError};
use crate::response::{
    segment_at, segment_stable, state_at, sweep, sweep_from, sweep_sharing, Event,
    FrequencyResponse, SweepConfig,
};
use serde::Serialize;

/// Extra initial guesses for solutions off the main branch (isolas).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ExtraStarts {
    /// Number of Ω values per row, evenly spread inside the row's range (0 disables).
    pub per_row: usize,
    /// Scale factors applied to the harmonics of the contact solution to form the guesses.
    pub amplitude_factors: Vec<f64>,
}

impl Default for ExtraStarts {
    fn default() -> Self {
        ExtraStarts {
            per_row: 3,
            amplitude_factors: vec![0.5, 2.0, 4.0],
        }
    }
}

/// A plane Ω × p (problem-file section `[map]`).
#[derive(Clone, Debug, PartialEq)]
pub struct MapConfig {
    /// The parameter on the y axis.
    pub param: Param,
    /// y range (inclusive).
    pub y_range: (f64, f64),
    /// Ω range (inclusive).
    pub x_range: (f64, f64),
    /// Grid points in Ω.
    pub nx: usize,
    /// Grid points in p.
    pub ny: usize,
    pub extra: ExtraStarts,
    /// Step caps of the row continuations (`map.max_domega`, `map.ds_max`,
    /// `map.max_angle_deg`). Coarser than a sweep's by default: states between branch points
    /// are interpolated and every state change is located on the branch anyway.
    pub max_domega: f64,
    pub ds_max: f64,
    pub max_angle_deg: f64,
    /// Harmonic-balance form, continuation and stability settings of every row.
    pub sweep: SweepConfig,
    /// The Ω range each row's branch is traced over, when wider than the plane's (`None`: the
    /// plane's): the branch then starts where the solution is unique, and only its part over
    /// the plane is analysed.
    pub trace_range: Option<(f64, f64)>,
    /// On a b plane, share the main branch of the largest b with every row whose back flank it
    /// stays clear of, instead of tracing the same branch again (`map.shift_rows`,
    /// docs/model.md §7.1).
    pub shift_rows: bool,
}

impl MapConfig {
    /// Default row step caps.
    pub const MAX_DOMEGA: f64 = 0.05;
    pub const DS_MAX: f64 = 0.2;
    pub const MAX_ANGLE_DEG: f64 = 10.0;

    /// The sweep settings of one row.
    pub fn row_sweep(&self) -> SweepConfig {
        let mut s = self.sweep.clone();
        (s.omega_min, s.omega_max) = self.trace_range.unwrap_or(self.x_range);
        if self.trace_range.is_some() {
            s.window = Some(self.x_range);
        }
        s.continuation.max_dparam = self.max_domega;
        s.continuation.ds_max = self.ds_max;
        s.continuation.max_angle_deg = self.max_angle_deg;
        s.continuation.ds = s.continuation.ds.min(self.ds_max);
        // Rows run in parallel; points within a row need not.
        s.parallel = false;
        s
    }
}

impl MapConfig {
    /// Range checks of the plane and its settings; errors name the problem-file key.
    pub fn validate(&self, model: &Model) -> Result<(), RangeError> {
        use crate::check::check_range as c;
        self.validate_settings()?;
        c("map.y_range", self.y_range.0, |_| true, "lo < hi")?;
        c(
            "map.y_range",
            self.y_range.1,
            |v| v > self.y_range.0 || (self.ny == 1 && v == self.y_range.0),
            "lo < hi (lo = hi for a single row)",
        )?;
        // Every row's model must be valid: check both ends of the range.
        for y in [self.y_range.0, self.y_range.1] {
            let m = model.with(self.param, y);
            m.validate().map_err(|e| RangeError {
                key: "map.y_range".into(),
                value: y,
                allowed: format!("values of {} for which {}", self.param.name(), e.allowed),
                reason: format!("{} at this end of the range: {}", e.key, e.reason),
            })?;
        }
        Ok(())
    }

    /// Range checks of everything but the plane's parameter range (the `[map]` keys are checked
    /// whether or not a map is computed).
    pub fn validate_settings(&self) -> Result<(), RangeError> {
        use crate::check::check_range as c;
        c(
            "map.x_range",
            self.x_range.0,
            |v| v > 0.0,
            "0 < x_lo < x_hi",
        )?;
        c(
            "map.x_range",
            self.x_range.1,
            |v| v > self.x_range.0,
            "0 < x_lo < x_hi",
        )?;
        crate::check::check_count("map.grid", self.nx, 2, 4001)?;
        crate::check::check_count("map.grid", self.ny, 1, 4001)?;
        crate::check::check_count("map.extra_starts", self.extra.per_row, 0, 1000)?;
        // The whole plane's work, bounded before any starts (docs/model.md §13).
        let cells = (self.nx * self.ny) as f64;
        crate::budget::check(
            "map.grid",
            cells,
            cells
                * crate::budget::POINTS_PER_MAP_CELL
                * crate::budget::point_seconds(&self.sweep.form),
        )?;
        crate::check::check_count(
            "map.extra_amplitude_factors",
            self.extra.amplitude_factors.len(),
            0,
            64,
        )?;
        for f in &self.extra.amplitude_factors {
            c(
                "map.extra_amplitude_factors",
                *f,
                |v| v > 0.0,
                "factors > 0",
            )?;
        }
        self.sweep.validate()?;
        self.row_sweep().continuation.validate_caps("map")
    }

    /// Grid values of Ω.
    pub fn xs(&self) -> Vec<f64> {
        crate::grid::linspace(self.x_range, self.nx)
    }

    /// Grid values of p.
    pub fn ys(&self) -> Vec<f64> {
        crate::grid::linspace(self.y_range, self.ny)
    }
}

/// A state change along a row, located on a branch.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Boundary {
    /// Row parameter value.
    pub y: f64,
    pub omega: f64,
    /// The event that changes the state: `fold`, `separation`, `back_contact`,
    /// `drive_contact_loss`, `period_doubling`, `neimark_sacker`.
    pub kind: &'static str,
    /// State just below and just above this Ω.
    pub below: String,
    pub above: String,
}

/// One row of the map.
#[derive(Clone, Debug)]
pub struct Row {
    pub y: f64,
    /// State at every grid Ω (`None` where the row failed).
    pub states: Vec<Option<State>>,
    pub boundaries: Vec<Boundary>,
    /// Branches found from the extra starts (not on the main branch).
    pub extra_branches: usize,
    /// Extra starts whose continuation failed (skipped).
    pub extra_failures: Vec<String>,
    /// Why the row failed, if it did.
    pub error: Option<String>,
    /// Branch points computed in this row.
    pub points: usize,
    /// Of those, the points whose Floquet exponents were continued from the previous point
    /// (the others computed by the dense Hill eigenproblem, or outside the plane's Ω range);
    /// and the runs of continued exponents redone densely after their check (docs/model.md
    /// §5.3). Summed over the row's branches, as in a sweep's `stats`.
    pub hill_continued: usize,
    pub hill_runs_redone: usize,
    /// Points of the main branch taken from the row at b = `shared_from` (docs/model.md
    /// §7.1), not counted in `points`.
    pub shared_points: usize,
    pub shared_from: Option<f64>,
}

/// The computed map.
#[derive(Clone, Debug)]
pub struct DomainMap {
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
    pub rows: Vec<Row>,
}

impl DomainMap {
    /// Label of grid point (i, j): `n/I`, or `?` where the row failed.
    pub fn label(&self, i: usize, j: usize) -> String {
        match &self.rows[j].states[i] {
            Some(s) => s.label(),
            None => "?".to_string(),
        }
    }

    /// Counts per label, sorted by label.
    pub fn counts(&self) -> Vec<(String, usize)> {
        // Counted by runs of one state along a row (neighbours mostly share their state): a
        // map of 400 000 points has some 10 000 runs and a dozen states.
        let mut by_state: Vec<(Option<State>, usize)> = Vec::new();
        for row in &self.rows {
            for run in row.states.chunk_by(|a, b| a == b) {
                match by_state.iter_mut().find(|(s, _)| *s == run[0]) {
                    Some((_, n)) => *n += run.len(),
                    None => by_state.push((run[0], run.len())),
                }
            }
        }
        let mut m = std::collections::BTreeMap::new();
        for (st, n) in by_state {
            *m.entry(st.map(|s| s.label()).unwrap_or_else(|| "?".into()))
                .or_insert(0usize) += n;
        }
        m.into_iter().collect()
    }
}

/// States at every (increasing) grid Ω: each segment visits only the grid points it covers.
fn grid_states(branches: &[FrequencyResponse], xs: &[f64], b: f64) -> Vec<State> {
    // The state is a count and a set: accumulated in place, no list per grid point.
    let mut states = vec![State::default(); xs.len()];
    for r in branches {
        let pts = &r.points;
        let last = pts.len().saturating_sub(2);
        for k in 0..pts.len().saturating_sub(1) {
            let (a, p) = (&pts[k], &pts[k + 1]);
            if !segment_stable(a, p) {
                continue;
            }
            let (lo, hi) = (a.omega().min(p.omega()), a.omega().max(p.omega()));
            let start = xs.partition_point(|&w| w < lo);
            for (i, &w) in xs.iter().enumerate().skip(start) {
                if w > hi {
                    break;
                }
                if let Some(t) = segment_at(a, p, w, k == last) {
                    let lmin = a.lambda_min + t * (p.lambda_min - a.lambda_min);
                    let lmax = a.lambda_max + t * (p.lambda_max - a.lambda_max);
                    states[i].add(Impact::classify(lmin, lmax, b));
                }
            }
        }
    }
    states
}

/// Compute one row: the main branch, the extra branches, the states and the boundaries.
/// `reference`: the main branch of a row at another b, whose part clear of this row's back
/// flank this row takes instead of tracing it (docs/model.md §7.1).
fn row(
    model: &Model,
    cfg: &MapConfig,
    y: f64,
    xs: &[f64],
    reference: Option<&FrequencyResponse>,
) -> Row {
    let m = model.with(cfg.param, y);
    let sc = cfg.row_sweep();
    let fail = |e: String| Row {
        y,
        states: vec![None; xs.len()],
        boundaries: Vec::new(),
        extra_branches: 0,
        extra_failures: Vec::new(),
        error: Some(e),
        points: 0,
        hill_continued: 0,
        hill_runs_redone: 0,
        shared_points: 0,
        shared_from: None,
    };
    // The reference row itself is the computed branch, not a shared one.
    let traced = match reference.filter(|r| r.b() != m.b) {
        Some(r) => sweep_sharing(&m, &sc, r).map(|(main, n)| (main, n, Some(r.b()))),
        None => sweep(&m, &sc).map(|main| (main, 0, None)),
    };
    let (main, shared_points, shared_from) = match traced {
        Ok(t) => t,
        Err(e) => return fail(format!("{} = {y}: {e}", cfg.param.name())),
    };
    let shared_from = shared_from.filter(|_| shared_points > 0);
    let mut branches = vec![main];
    let (extra, extra_failures) = extra_branches(&m, &sc, cfg, &mut branches);
    let states = grid_states(&branches, xs, m.b)
        .into_iter()
        .map(Some)
        .collect();
    // Boundaries: at every located event, compare the states just below and just above.
    let mut boundaries = Vec::new();
    for r in &branches {
        for p in r.points.iter().filter(|p| p.event.is_some()) {
            let w = p.omega();
            let d = 1e-9 * (1.0 + w.abs());
            let below = state_at(&branches, w - d);
            let above = state_at(&branches, w + d);
            if below != above {
                boundaries.push(Boundary {
                    y,
                    omega: w,
                    kind: p.event.map(|e| e.name()).unwrap_or(""),
                    below: below.label(),
                    above: above.label(),
                });
            }
        }
    }
    boundaries.sort_by(|a, b| a.omega.total_cmp(&b.omega));
    boundaries.dedup_by(|a, b| (a.omega - b.omega).abs() < 1e-12 && a.kind == b.kind);
    Row {
        y,
        states,
        boundaries,
        extra_branches: extra,
        extra_failures,
        error: None,
        // The work counters count what this row computed.
        points: branches.iter().map(|r| r.points.len()).sum::<usize>() - shared_points,
        hill_continued: branches.iter().map(|r| r.stats.hill_continued).sum(),
        hill_runs_redone: branches.iter().map(|r| r.stats.hill_runs_redone).sum(),
        shared_points,
        shared_from,
    }
}

/// Look for solutions off the known branches at a few Ω, continue each new one both ways, and
/// add the new branches. Returns how many were added and the failures (an extra start whose
/// continuation fails is skipped; the row keeps its other branches).
fn extra_branches(
    m: &Model,
    sc: &SweepConfig,
    cfg: &MapConfig,
    branches: &mut Vec<FrequencyResponse>,
) -> (usize, Vec<String>) {
    let k = cfg.extra.per_row;
    let mut failures = Vec::new();
    if k == 0 {
        return (0, failures);
    }
    let mut sys = Hbm::new(m, &sc.form);
    let mut added = 0;
    for s in 1..=k {
        let (lo, hi) = cfg.x_range;
        let w = lo + (hi - lo) * s as f64 / (k + 1) as f64;
        for &factor in &cfg.extra.amplitude_factors {
            let mut x = sys.linear_guess(w);
            for v in x.iter_mut().skip(1) {
                *v *= factor;
            }
            if solve_at(&mut sys, &mut x, w, &sc.solver).is_err() {
                continue;
            }
            if on_known_branch(branches, w, &x) {
                continue;
            }
            // A new solution: continue it both ways; an isola closes on itself.
            let up = match sweep_from(&mut sys, &x, w, 1.0, sc) {
                Ok(r) => r,
                Err(e) => {
                    failures.push(format!("extra start at Ω = {w}: {e}"));
                    continue;
                }
            };
            let closed = up.closed;
            branches.push(up);
            if !closed {
                match sweep_from(&mut sys, &x, w, -1.0, sc) {
                    Ok(r) => branches.push(r),
                    Err(e) => failures.push(format!("extra start at Ω = {w} (downwards): {e}")),
                }
            }
            added += 1;
        }
    }
    (added, failures)
}

/// Whether the solution x at Ω lies on one of the branches (within interpolation accuracy).
fn on_known_branch(branches: &[FrequencyResponse], w: f64, x: &[f64]) -> bool {
    let scale = 1.0 + x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    branches.iter().any(|r| {
        r.solutions_at(w).any(|sol| {
            let d = r
                .harmonics(&sol)
                .iter()
                .zip(x)
                .map(|(u, y)| (u - y).abs())
                .fold(0.0, f64::max);
            d < 1e-2 * scale
        })
    })
}

/// Compute the map. `progress` is called after every finished row (from worker threads).
pub fn domain_map(
    model: &Model,
    cfg: &MapConfig,
    progress: &(dyn Fn() + Sync),
) -> Result<DomainMap, RangeError> {
    use rayon::prelude::*;
    model.validate()?;
    cfg.validate(model)?;
    let xs = cfg.xs();
    let ys = cfg.ys();
    // A b plane: the main branch at the largest b serves every row whose back flank it stays
    // clear of (docs/model.md §7.1). It is traced first, and again by its own row only if it
    // failed.
    let b_max = ys.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let reference = (cfg.param == Param::B && cfg.shift_rows)
        .then(|| sweep(&model.with(Param::B, b_max), &cfg.row_sweep()).ok())
        .flatten();
    let rows: Vec<Row> = ys
        .par_iter()
        .map(|&y| {
            let r = row(model, cfg, y, &xs, reference.as_ref());
            progress();
            r
        })
        .collect();
    Ok(DomainMap { xs, ys, rows })
}

/// Event names that can bound a region (for documentation and tests).
pub fn boundary_kinds() -> Vec<&'static str> {
    use crate::stability::Crossing;
    [
        Event::Fold,
        Event::Separation,
        Event::BackContact,
        Event::DriveContactLoss,
        Event::Bifurcation(Crossing::PeriodDoubling),
        Event::Bifurcation(Crossing::NeimarkSacker),
        Event::Bifurcation(Crossing::Fold),
    ]
    .iter()
    .map(|e| e.name())
    .collect()
}
