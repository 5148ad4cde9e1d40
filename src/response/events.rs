//! Events on a branch (docs/model.md §4–6) as values: folds (located by the stepper while it
//! traces), grazing conditions and stability changes (located here on each segment between
//! consecutive branch points). Every location goes through the one root finder of
//! [`crate::continuation::locate_event`].

use super::pipeline::{point_of, stability_near};
use super::{SweepConfig, SweepPoint};
use crate::continuation::{self, Point, PointKind};
use crate::hbm::Hbm;
use crate::stability::tracking::Track;
use crate::stability::{Crossing, Stability, StabilityError, StabilitySettings};
use serde::Serialize;

/// A located event on the branch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Event {
    /// Fold (limit point) in Ω.
    Fold,
    /// λmin = b: the teeth start to separate (impact index 0 ↔ 1).
    Separation,
    /// λmin = −b: back-side contact starts (1 ↔ 2).
    BackContact,
    /// λmax = b: drive-side contact is lost altogether.
    DriveContactLoss,
    /// Stability change other than at a fold.
    Bifurcation(Crossing),
}

impl Event {
    pub fn name(self) -> &'static str {
        match self {
            Event::Fold => "fold",
            Event::Separation => "separation",
            Event::BackContact => "back_contact",
            Event::DriveContactLoss => "drive_contact_loss",
            Event::Bifurcation(c) => c.name(),
        }
    }
}

/// The grazing conditions of docs/model.md §6 as functions that change sign at the event.
pub(super) fn graze_value(ev: Event, lambda_min: f64, lambda_max: f64, b: f64) -> f64 {
    match ev {
        Event::Separation => lambda_min - b,
        Event::BackContact => lambda_min + b,
        _ => lambda_max - b,
    }
}

/// The exponents continued along the iterates of an event location, each from the segment's
/// first point (with its slope, for the linear predictor) unless the latest iterate is four
/// times nearer (then from that one, restarted: the iterates jump back and forth, so there is
/// no slope to extrapolate); the largest real part is the event function.
#[derive(Default)]
struct Chain {
    /// The exponents at the latest iterate.
    latest: Option<Track>,
    /// The latest two iterates (`y`) with their stability: the located point is one of them,
    /// and its stability is not computed again.
    seen: Vec<(Vec<f64>, Stability)>,
}

impl Chain {
    /// The event function at `p`: the largest real part of the exponents continued from the
    /// latest iterate or from `near`, the segment's first point (see [`Chain`]).
    fn max_re(&mut self, sys: &mut Hbm, p: &Point, st: &StabilitySettings, near: &Track) -> f64 {
        match stability_near(sys, p, st, Some(self.start_for(p, near))) {
            Ok((mut t, _)) => {
                let v = t.stability.max_re;
                if self.seen.len() == 2 {
                    self.seen.remove(0);
                }
                self.seen.push((p.y.clone(), t.take_stability()));
                // The iterates jump back and forth: no extrapolation from them.
                self.latest = Some(t.restarted());
                v
            }
            Err(_) => f64::NAN,
        }
    }

    /// The exponents to continue from to `p`: the latest iterate only when it is much nearer
    /// than `near` (from it the predictor is constant, from the segment's start it
    /// extrapolates that point's slope).
    fn start_for<'t>(&'t self, p: &Point, near: &'t Track) -> &'t Track {
        let d = |t: &Track| (p.s - t.position()).abs();
        match &self.latest {
            Some(l) if d(l) <= 0.25 * d(near) => l,
            _ => near,
        }
    }

    /// The stability computed at the iterate `p`, if it was one of the latest two.
    fn at(&self, p: &Point) -> Option<&Stability> {
        self.seen.iter().find(|(y, _)| *y == p.y).map(|(_, s)| s)
    }
}

/// The events to locate on the segment between consecutive points `a` and `b`: the grazing
/// conditions that change sign, and a change of stability away from folds (a fold is a branch
/// point already).
pub(super) fn events_to_locate(a: &SweepPoint, b: &SweepPoint, backlash: f64) -> Vec<Event> {
    // Outside the analysis window nothing is located.
    if !(a.analysed && b.analysed) {
        return Vec::new();
    }
    let mut out: Vec<Event> = [
        Event::Separation,
        Event::BackContact,
        Event::DriveContactLoss,
    ]
    .into_iter()
    .filter(|&ev| {
        let ga = graze_value(ev, a.lambda_min, a.lambda_max, backlash);
        let gb = graze_value(ev, b.lambda_min, b.lambda_max, backlash);
        ga * gb < 0.0
    })
    .collect();
    let fold_adjacent = a.point.kind == PointKind::Fold || b.point.kind == PointKind::Fold;
    if !fold_adjacent && a.stability.stable != b.stability.stable {
        out.push(Event::Bifurcation(Crossing::Fold));
    }
    out
}

/// Events located on one segment, and how many failed to be located.
pub(super) type SegmentEvents = (Vec<SweepPoint>, usize);

/// The events located on the branch segment between consecutive points `a` and `b` (`near`:
/// the exponents at `a`), in branch order, and how many failed to be located.
pub(super) fn events_between(
    sys: &mut Hbm,
    a: &SweepPoint,
    b: &SweepPoint,
    near: &Track,
    cfg: &SweepConfig,
) -> Result<SegmentEvents, StabilityError> {
    let st = cfg.stability;
    let mut found: Vec<SweepPoint> = Vec::new();
    let mut unlocated = 0;
    let piecewise = sys.has_creases();
    for ev in events_to_locate(a, b, sys.model().b) {
        // Stability changes are located on the exponents continued from a.
        let stability_change = matches!(ev, Event::Bifurcation(_));
        let mut chain = Chain::default();
        // The exponents jump where an AFT sample enters or leaves contact (§4.5).
        let mut creases = |s: &mut Hbm, q: &Point, out: &mut Vec<f64>| s.creases(q.x(), out);
        let located = continuation::locate_event(
            sys,
            &a.point,
            &b.point,
            |s, q| {
                if stability_change {
                    chain.max_re(s, q, &st, near)
                } else {
                    let (lmin, lmax) = s.lambda_extremes(q.x());
                    graze_value(ev, lmin, lmax, s.model().b)
                }
            },
            (stability_change && piecewise)
                .then_some(&mut creases as continuation::Creases<'_, Hbm>),
            &cfg.solver,
            cfg.continuation.locate_tol,
        );
        let Some(p) = located else {
            unlocated += 1;
            continue;
        };
        let stability = match chain.at(&p) {
            Some(known) => known.clone(),
            None => {
                stability_near(sys, &p, &st, Some(chain.start_for(&p, near)))?
                    .0
                    .stability
            }
        };
        let mut sp = point_of(sys, p, stability, true);
        if stability_change {
            sp.event = Some(Event::Bifurcation(sp.stability.crossing(sp.omega())));
            sp.stable = false;
        } else {
            sp.event = Some(ev);
        }
        found.push(sp);
    }
    found.sort_by(|x, y| x.point.s.total_cmp(&y.point.s));
    Ok((found, unlocated))
}
