//! The summaries of a branch a designer reads (docs/model.md §4, §6): folds, jump intervals
//! between fold pairs, the peak of the stable solutions, impact intervals and bifurcations.

use super::query::{segment_impact, segment_stable};
use super::{
    Bifurcation, Coverage, Event, Fold, FrequencyResponse, ImpactInterval, Jump, Peak, SweepPoint,
    SweepStats,
};
use crate::continuation::Branch;
use crate::hbm::Form;
use crate::model::Model;

impl Coverage {
    /// The Ω extent of a branch's points within `range` (a branch is connected, so its Ω
    /// projection is one interval) and the parts of the range left out.
    fn of(points: &[SweepPoint], range: (f64, f64)) -> Coverage {
        let (lo, hi) = points
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.omega()), b.max(p.omega()))
            });
        let covered = if lo <= hi {
            (lo, hi)
        } else {
            (range.0, range.0)
        };
        // Ends are put exactly on the bounds; allow for the solve's rounding only.
        let tol = 1e-9 * (range.1 - range.0);
        let mut missing = Vec::new();
        if covered.0 > range.0 + tol {
            missing.push((range.0, covered.0));
        }
        if covered.1 < range.1 - tol {
            missing.push((covered.1, range.1));
        }
        Coverage { covered, missing }
    }
}

pub(super) fn summarise(
    points: Vec<SweepPoint>,
    branch: &Branch,
    model: &Model,
    form: Form,
    omega_range: (f64, f64),
) -> FrequencyResponse {
    let b = model.b;
    let n = points.first().map(|p| p.point.y.len() - 1).unwrap_or(0);
    let folds: Vec<(usize, Fold)> = points
        .iter()
        .enumerate()
        .filter(|(_, p)| p.event == Some(Event::Fold))
        .map(|(i, p)| {
            (
                i,
                Fold {
                    omega: p.omega(),
                    lambda_amp: p.lambda_amp(),
                },
            )
        })
        .collect();
    let jumps = jumps_of(&points, &folds, n);
    let peak = peak_of(&points);
    let impacts = impact_intervals(&points, b);
    let bifurcations = points
        .iter()
        .filter_map(|p| match p.event {
            Some(Event::Bifurcation(kind)) => Some(Bifurcation {
                omega: p.omega(),
                lambda_amp: p.lambda_amp(),
                kind,
            }),
            _ => None,
        })
        .collect();
    let stats = SweepStats {
        points: points.len(),
        steps: branch.steps,
        rejected_steps: branch.rejected,
        corrector_iterations: branch.iterations,
        evaluations: branch.evaluations,
        hill_inconsistent: points.iter().filter(|p| !p.stability.consistent).count(),
        unlocated_events: 0,
        hill_continued: 0,
        hill_runs_redone: 0,
        refined_samples: None,
    };
    let coverage = Coverage::of(&points, omega_range);
    FrequencyResponse {
        coverage,
        model: model.clone(),
        form,
        omega_range,
        points,
        folds: folds.into_iter().map(|(_, f)| f).collect(),
        jumps,
        peak,
        impacts,
        bifurcations,
        stats,
        closed: branch.closed,
    }
}

/// The jumps: pairs of consecutive folds where the branch first turns back.
fn jumps_of(points: &[SweepPoint], folds: &[(usize, Fold)], n: usize) -> Vec<Jump> {
    // A fold turns the branch back if the tangent's Ω component had the sign it started with
    // (forward for a sweep, backward for a branch traced towards Ω_min).
    let start_dir = points
        .first()
        .map(|p| p.point.tangent[n].signum())
        .unwrap_or(1.0);
    let turns_back = |i: usize| -> bool {
        let before = points[..i]
            .iter()
            .rev()
            .find(|p| p.event != Some(Event::Fold));
        before
            .map(|p| p.point.tangent[n] * start_dir > 0.0)
            .unwrap_or(true)
    };
    let mut jumps = Vec::new();
    let mut k = 0;
    while k < folds.len() {
        let (i, f) = folds[k];
        if turns_back(i) {
            if let Some(&(_, g)) = folds.get(k + 1) {
                jumps.push(Jump {
                    omega_lo: g.omega.min(f.omega),
                    omega_hi: g.omega.max(f.omega),
                });
                k += 2;
                continue;
            }
        }
        k += 1;
    }
    jumps
}

/// The largest λ amplitude of the stable solutions.
fn peak_of(points: &[SweepPoint]) -> Option<Peak> {
    // Peak over the stable solutions; a marginal point (fold, bifurcation) counts when it bounds
    // a stable stretch, since the stable branch reaches it.
    let usable = |i: usize| -> bool {
        points[i].stable
            || (points[i].event.is_some()
                && ((i > 0 && points[i - 1].stable)
                    || points.get(i + 1).map(|p| p.stable).unwrap_or(false)))
    };
    (0..points.len())
        .filter(|&i| usable(i))
        .max_by(|&a, &b| points[a].lambda_amp().total_cmp(&points[b].lambda_amp()))
        .map(|i| Peak {
            omega: points[i].omega(),
            lambda_amp: points[i].lambda_amp(),
        })
}

/// The impact intervals of the branch.
fn impact_intervals(points: &[SweepPoint], b: f64) -> Vec<ImpactInterval> {
    // Impact intervals: maximal runs of branch segments with one (impact, stability) where
    // impact ≠ 0. Events split the segments exactly where the index or stability changes, so
    // each segment has one state: its stability (`segment_stable`) and the impact index at its
    // midpoint.
    let mut impacts: Vec<ImpactInterval> = Vec::new();
    let mut open: Option<ImpactInterval> = None;
    for seg in points.windows(2) {
        let (a, c) = (&seg[0], &seg[1]);
        let key = (segment_impact(a, c, b), segment_stable(a, c));
        let (lo, hi) = (a.omega().min(c.omega()), a.omega().max(c.omega()));
        match open.as_mut() {
            Some(iv) if (iv.index, iv.stable) == key => {
                iv.omega_lo = iv.omega_lo.min(lo);
                iv.omega_hi = iv.omega_hi.max(hi);
            }
            _ => {
                if let Some(iv) = open.take() {
                    impacts.push(iv);
                }
                if key.0.impacts() {
                    open = Some(ImpactInterval {
                        omega_lo: lo,
                        omega_hi: hi,
                        index: key.0,
                        stable: key.1,
                    });
                }
            }
        }
    }
    if let Some(iv) = open {
        impacts.push(iv);
    }
    impacts
}
