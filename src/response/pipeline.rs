//! The analysis of a traced branch (docs/model.md §5): stability of every point — continued
//! exponents in runs started by a dense anchor, checked at each run's end — λ extremes and
//! impact index, and the located events, optionally overlapping the continuation.

use super::events::{events_between, events_to_locate, SegmentEvents};
use super::summary::summarise;
use super::Event;
use super::{trace_from, FrequencyResponse, SweepConfig, SweepError, SweepPoint};
use crate::continuation::{Branch, Point, PointKind};
use crate::hbm::Hbm;
use crate::impact::Impact;
use crate::stability::tracking::{self, Track};
use crate::stability::{hill_block, Stability, StabilityError, StabilitySettings};
use rayon::prelude::*;

/// Stability of a point, continued from a neighbour's exponents where that is reliable
/// ([`crate::stability::tracking`]), else the dense Hill computation.
pub(super) fn stability_near(
    sys: &mut Hbm,
    p: &Point,
    st: &StabilitySettings,
    near: Option<&Track>,
) -> Result<(Track, bool), StabilityError> {
    if st.track {
        if let Some(t) = near.and_then(|t| continued(sys, t, p, st)) {
            return Ok((t, true));
        }
    }
    let (s, dp) = sys.linearisation(p.x());
    let t = tracking::start(s, p.s, p.param(), &hill_block(dp, st), st, near)?;
    Ok((t, false))
}

/// The exponents of `prev` continued to the branch point `p`; `None` when that is not reliable.
fn continued(sys: &mut Hbm, prev: &Track, p: &Point, st: &StabilitySettings) -> Option<Track> {
    if !prev.continuable() {
        return None;
    }
    let (s, dp) = sys.linearisation(p.x());
    tracking::step(prev, s, p.s, p.param(), &hill_block(dp, st), st)
}

/// The dense Hill computation at the branch point `p`.
fn dense(sys: &mut Hbm, p: &Point, st: &StabilitySettings) -> Result<Stability, StabilityError> {
    let (s, dp) = sys.linearisation(p.x());
    crate::stability::hill(s, p.param(), &hill_block(dp, st), st)
}

/// A run of consecutive branch points analysed with continued exponents.
struct AnalysedRun {
    /// The points' analyses, each with the [`Point::shell`] of its branch point.
    points: Vec<SweepPoint>,
    /// The points' exponents with what continues them; released ([`Track::release`]) where
    /// nothing will continue from or locate an event with them.
    tracks: Vec<Track>,
    /// Points whose exponents were continued.
    continued: usize,
    /// The last point's exponents were continued, and their continuation to the first point
    /// of the next run (the check against that run's dense anchor), if it was reliable.
    last_continued: bool,
    lookahead: Option<Stability>,
    /// The dense computation at the run's last point, the check where there is no lookahead.
    end_dense: Option<Stability>,
}

/// The points of one run, with their neighbours on the branch (for the analysis window).
struct Piece<'a> {
    prev: Option<&'a Point>,
    pts: &'a [Point],
    next: Option<&'a Point>,
}

impl<'a> Piece<'a> {
    /// Points `i..end` of `pts` with their neighbours (the next one only if `with_next`).
    fn of(pts: &'a [Point], i: usize, end: usize, with_next: bool) -> Self {
        Piece {
            prev: i.checked_sub(1).and_then(|j| pts.get(j)),
            pts: &pts[i..end],
            next: if with_next { pts.get(end) } else { None },
        }
    }
}

/// Whether the branch point `p` (between `prev` and `next`) is analysed: every point without a
/// window; with one, the ends of every segment that overlaps it.
fn in_window(
    window: Option<(f64, f64)>,
    prev: Option<&Point>,
    p: &Point,
    next: Option<&Point>,
) -> bool {
    let Some((lo, hi)) = window else {
        return true;
    };
    let overlaps = |q: Option<&Point>| {
        q.is_some_and(|q| p.param().min(q.param()) <= hi && p.param().max(q.param()) >= lo)
    };
    (p.param() >= lo && p.param() <= hi) || overlaps(prev) || overlaps(next)
}

fn analyse_run(
    sys: &mut Hbm,
    piece: Piece<'_>,
    cfg: &SweepConfig,
) -> Result<AnalysedRun, StabilityError> {
    let mut run = AnalysedRun::with_capacity(piece.pts.len());
    run.extend(sys, &piece, cfg)?;
    run.close(sys, piece.pts.last(), piece.next, cfg)?;
    Ok(run)
}

impl AnalysedRun {
    fn with_capacity(n: usize) -> Self {
        AnalysedRun {
            points: Vec::with_capacity(n),
            tracks: Vec::with_capacity(n),
            continued: 0,
            last_continued: false,
            lookahead: None,
            end_dense: None,
        }
    }

    /// Analyse the points of `piece`, which continue this run (its first point is the run's
    /// first, or follows the run's last).
    fn extend(
        &mut self,
        sys: &mut Hbm,
        piece: &Piece<'_>,
        cfg: &SweepConfig,
    ) -> Result<(), StabilityError> {
        let st = &cfg.stability;
        let pts = piece.pts;
        for (j, p) in pts.iter().enumerate() {
            let before = if j == 0 { piece.prev } else { pts.get(j - 1) };
            let after = pts.get(j + 1).or(piece.next);
            if !in_window(cfg.window, before, p, after) {
                let stability = Stability::not_analysed();
                self.points
                    .push(analysis_of(sys, p, stability.clone(), false));
                self.tracks.push(Track::detached(stability, p.s));
                self.last_continued = false;
                continue;
            }
            let (mut t, cont) = stability_near(sys, p, st, self.tracks.last())?;
            self.continued += cont as usize;
            self.last_continued = cont;
            self.points
                .push(analysis_of(sys, p, t.take_stability(), true));
            self.tracks.push(t);
            self.release_behind(sys.model().b);
        }
        Ok(())
    }

    /// Hands the buffers of the track before the last one to the next continued step
    /// ([`Track::release`]) unless an event is to be located on the segment between them: only
    /// the last track is continued from, and an event is located from the exponents at its
    /// segment's start. The test is the one that selects the segments whose events are
    /// located ([`events_to_locate`], in `analyse_chunk` and `finish_branch`).
    fn release_behind(&mut self, backlash: f64) {
        let n = self.points.len();
        if n < 2 || !events_to_locate(&self.points[n - 2], &self.points[n - 1], backlash).is_empty()
        {
            return;
        }
        self.tracks[n - 2].release();
    }

    /// The check of the run's end (`last`: its last point, `next`: the branch point after
    /// it): its exponents continued to the next run's anchor (when that anchor is analysed for
    /// certain), else the dense computation at its last point.
    fn close(
        &mut self,
        sys: &mut Hbm,
        last: Option<&Point>,
        next: Option<&Point>,
        cfg: &SweepConfig,
    ) -> Result<(), StabilityError> {
        let st = &cfg.stability;
        let next = next.filter(|q| last.is_some_and(|l| in_window(cfg.window, Some(l), q, None)));
        if let (true, Some(q), Some(t)) = (self.last_continued, next, self.tracks.last()) {
            self.lookahead = continued(sys, t, q, st).map(|t| t.stability);
        }
        if let (true, None, Some(p)) = (self.last_continued, &self.lookahead, last) {
            self.end_dense = Some(dense(sys, p, st)?);
        }
        Ok(())
    }
}

/// The same exponents (to 1e-7, relative) and verdict.
fn same_stability(a: &Stability, b: &Stability) -> bool {
    a.stable == b.stable && tracking::same_exponents(&a.exponents, &b.exponents, 1e-7)
}

/// The sweep point of the branch point `p` with its stability: λ extremes, impact index, the
/// stable verdict (a fold is marginal) and a fold's event.
pub(super) fn point_of(
    sys: &mut Hbm,
    p: Point,
    stability: Stability,
    analysed: bool,
) -> SweepPoint {
    let q = analysis_of(sys, &p, stability, analysed);
    SweepPoint { point: p, ..q }
}

/// The per-point quantities of [`point_of`] with the point's [`Point::shell`]: the runs of a
/// branch are analysed from the branch's points, which [`finish_branch`] then moves into
/// them (a run's points would otherwise be copies).
fn analysis_of(sys: &mut Hbm, p: &Point, stability: Stability, analysed: bool) -> SweepPoint {
    let (lmin, lmax) = sys.lambda_extremes(p.x());
    let b = sys.model().b;
    SweepPoint {
        point: p.shell(),
        lambda_min: lmin,
        lambda_max: lmax,
        stable: stability.stable && p.kind != PointKind::Fold,
        stability,
        impact: Impact::classify(lmin, lmax, b),
        event: (p.kind == PointKind::Fold).then_some(Event::Fold),
        analysed,
    }
}

/// Analyse a traced branch: per-point quantities, located events, summaries.
pub(super) fn analyse_branch(
    sys: &mut Hbm,
    branch: Branch,
    cfg: &SweepConfig,
) -> Result<FrequencyResponse, SweepError> {
    let st = cfg.stability;
    let pts = &branch.points;
    // Runs of `run_length` points, each started by a dense anchor, are independent once the
    // branch is traced: in parallel, one system copy (with its FFT buffers) per worker. The run
    // boundaries are fixed, so the result does not depend on the scheduling.
    let k = run_length(&st);
    let starts: Vec<usize> = (0..pts.len()).step_by(k).collect();
    let run_at = |s: &mut Hbm, i: usize| {
        let end = (i + k).min(pts.len());
        analyse_run(s, Piece::of(pts, i, end, true), cfg)
    };
    let runs = for_each_index(sys, &starts, cfg.parallel, run_at)?;
    finish_branch(sys, branch, runs, Vec::new(), cfg)
}

/// `f` at every index, in parallel (one system copy per worker) or in order, results in the
/// order of the indices.
fn for_each_index<T: Send, E: Send>(
    sys: &mut Hbm,
    idx: &[usize],
    parallel: bool,
    f: impl Fn(&mut Hbm, usize) -> Result<T, E> + Sync + Send,
) -> Result<Vec<T>, E> {
    if parallel {
        // All results first, then the first error in index order (not whichever a worker
        // met first), so that the outcome does not depend on the scheduling.
        let all: Vec<Result<T, E>> = idx
            .par_iter()
            .map_init(|| sys.clone(), |s, &i| f(s, i))
            .collect();
        all.into_iter().collect()
    } else {
        idx.iter().map(|&i| f(sys, i)).collect()
    }
}

/// Points per run of continued exponents (one when every point is computed densely).
fn run_length(st: &StabilitySettings) -> usize {
    if st.track {
        st.anchor_every.max(1)
    } else {
        1
    }
}

/// Points per chunk of a run analysed while the branch is traced. A run's chunks are
/// analysed in order, each as soon as its points (and the one after them) exist, so that the
/// analysis keeps pace with the continuation instead of waiting for a run's last point (the
/// last run would otherwise start only when the trace ends).
const CHUNK: usize = 16;

/// One run of the streamed analysis.
struct Slot {
    /// The run so far with its system copy; `None` while a chunk of it is analysed and after
    /// its last chunk (or a failure) handed it over.
    work: Option<(AnalysedRun, Hbm)>,
    /// Points of the run analysed or being analysed.
    taken: usize,
}

/// What the continuation and the analysis tasks share while the branch is traced.
#[derive(Default)]
struct Live {
    pts: Vec<Point>,
    traced: bool,
    slots: Vec<Slot>,
    /// Slots before this one have every point taken: [`Stream::pump`] starts here, so that a
    /// branch of many short runs (one point each without continued exponents) costs no
    /// quadratic scan.
    open: usize,
}

/// The fixed inputs of the streamed analysis and its results.
struct Stream<'a> {
    cfg: &'a SweepConfig,
    template: Hbm,
    k: usize,
    live: std::sync::Mutex<Live>,
    done: std::sync::Mutex<Vec<(usize, Result<AnalysedRun, StabilityError>)>>,
    located: std::sync::Mutex<Vec<(usize, Result<SegmentEvents, StabilityError>)>>,
}

impl<'a> Stream<'a> {
    /// Start the analysis of every chunk that is ready and whose run is idle.
    fn pump<'s>(&'s self, sc: &rayon::Scope<'s>) {
        let Ok(mut live) = self.live.lock() else {
            return;
        };
        let live = &mut *live;
        while live.slots.len() * self.k < live.pts.len() {
            let sys = self.template.clone();
            // Room for a few chunks; a long run grows (`anchor_every` may be large).
            let run = AnalysedRun::with_capacity(self.k.min(8 * CHUNK));
            live.slots.push(Slot {
                work: Some((run, sys)),
                taken: 0,
            });
        }
        while live.slots.get(live.open).is_some_and(|s| s.taken == self.k) {
            live.open += 1;
        }
        let open = live.open;
        for (r, slot) in live.slots.iter_mut().enumerate().skip(open) {
            let start = r * self.k;
            let a = start + slot.taken;
            let run_end = if live.traced {
                (start + self.k).min(live.pts.len())
            } else {
                start + self.k
            };
            let b = (a + CHUNK).min(run_end);
            // Ready: the chunk's points and the one after them exist (or the branch ended).
            let ready = a < b && (b < live.pts.len() || (live.traced && b <= live.pts.len()));
            if !ready {
                continue;
            }
            // Idle: no chunk of this run is being analysed.
            let Some((run, sys)) = slot.work.take() else {
                continue;
            };
            slot.taken = b - start;
            let prev = a.checked_sub(1).map(|j| live.pts[j].clone());
            let chunk = live.pts[a..b].to_vec();
            let next = live.pts.get(b).cloned();
            let last_chunk = b == run_end;
            sc.spawn(move |sc| {
                self.analyse_chunk(sc, r, run, sys, (prev, chunk, next), last_chunk)
            });
        }
    }

    /// Analyse one chunk of run `r`; the run's last chunk also checks its end and hands the
    /// run over. Each segment holding events becomes a task of its own (locating a stability
    /// change takes many solutions).
    fn analyse_chunk<'s>(
        &'s self,
        sc: &rayon::Scope<'s>,
        r: usize,
        mut run: AnalysedRun,
        mut sys: Hbm,
        (prev, chunk, next): (Option<Point>, Vec<Point>, Option<Point>),
        last_chunk: bool,
    ) {
        let start = r * self.k;
        let before = run.points.len();
        let piece = Piece {
            prev: prev.as_ref(),
            pts: &chunk,
            next: next.as_ref(),
        };
        let mut result = run.extend(&mut sys, &piece, self.cfg);
        if result.is_ok() {
            for j in before.max(1)..run.points.len() {
                let (a, b) = (&run.points[j - 1], &run.points[j]);
                if events_to_locate(a, b, sys.model().b).is_empty() {
                    continue;
                }
                // The segment's ends with their points (the run holds shells): the chunk's,
                // and before them `prev` (always there: j − 1 ≥ before − 1, and a chunk after
                // the run's first has the point before it; were one missing, `finish_branch`
                // would locate the segment, as every segment not located here).
                let point = |i: usize| match i.checked_sub(before) {
                    Some(c) => chunk.get(c),
                    None => prev.as_ref().filter(|_| i + 1 == before),
                };
                let (Some(pa), Some(pb)) = (point(j - 1), point(j)) else {
                    continue;
                };
                let a = SweepPoint {
                    point: pa.clone(),
                    ..a.clone()
                };
                let b = SweepPoint {
                    point: pb.clone(),
                    ..b.clone()
                };
                let t = run.tracks[j - 1].clone();
                let mut s = self.template.clone();
                sc.spawn(move |_| {
                    let e = events_between(&mut s, &a, &b, &t, self.cfg);
                    if let Ok(mut d) = self.located.lock() {
                        d.push((start + j - 1, e));
                    }
                });
            }
            if last_chunk {
                result = run.close(&mut sys, chunk.last(), next.as_ref(), self.cfg);
            }
        }
        if last_chunk || result.is_err() {
            if let Ok(mut d) = self.done.lock() {
                d.push((start, result.map(|()| run)));
            }
            return;
        }
        if let Ok(mut live) = self.live.lock() {
            live.slots[r].work = Some((run, sys));
        }
        self.pump(sc);
    }
}

/// Trace the branch through `x` at Ω = `omega` and analyse it while it is traced: the runs of
/// [`run_length`] points are analysed chunk by chunk as the continuation produces them
/// ([`CHUNK`]), so the analysis overlaps the continuation. The same runs, each analysed in the
/// same order, as [`analyse_branch`], so the same result.
pub(super) fn trace_and_analyse(
    sys: &mut Hbm,
    x: &[f64],
    omega: f64,
    direction: f64,
    cfg: &SweepConfig,
) -> Result<FrequencyResponse, SweepError> {
    let stream = Stream {
        cfg,
        template: sys.clone(),
        k: run_length(&cfg.stability),
        live: Default::default(),
        done: Default::default(),
        located: Default::default(),
    };
    let traced = rayon::scope(|sc| {
        let stream = &stream;
        let branch = trace_from(sys, x, omega, direction, cfg, |p| {
            if let Ok(mut live) = stream.live.lock() {
                live.pts.push(p.clone());
            }
            stream.pump(sc);
        });
        if branch.is_ok() {
            if let Ok(mut live) = stream.live.lock() {
                live.traced = true;
            }
            stream.pump(sc);
        }
        branch
    });
    let branch = traced?;
    let mut done = stream.done.into_inner().unwrap_or_default();
    done.sort_by_key(|(i, _)| *i);
    let runs = done
        .into_iter()
        .map(|(_, r)| r)
        .collect::<Result<Vec<AnalysedRun>, _>>()?;
    let mut events = stream.located.into_inner().unwrap_or_default();
    events.sort_by_key(|(k, _)| *k);
    finish_branch(sys, branch, runs, events, cfg)
}

/// Checks the runs, moves the branch's points into their analyses, then locates the events and
/// summarises the branch.
fn finish_branch(
    sys: &mut Hbm,
    mut branch: Branch,
    mut runs: Vec<AnalysedRun>,
    events: Vec<(usize, Result<SegmentEvents, StabilityError>)>,
    cfg: &SweepConfig,
) -> Result<FrequencyResponse, SweepError> {
    let st = cfg.stability;
    let pts = &branch.points;
    let k = run_length(&st);
    let starts: Vec<usize> = (0..pts.len()).step_by(k).collect();
    // Check every run that ends on continued exponents against the dense computation at the
    // next anchor (or at its own last point); redo a run that disagrees densely.
    let mut redone = 0;
    let mut early: Vec<Option<Result<SegmentEvents, StabilityError>>> =
        (0..pts.len().saturating_sub(1)).map(|_| None).collect();
    for (k, e) in events {
        if let Some(l) = early.get_mut(k) {
            *l = Some(e);
        }
    }
    for r in 0..runs.len() {
        if !runs[r].last_continued {
            continue;
        }
        let ok = match (&runs[r].lookahead, runs.get(r + 1), &runs[r].end_dense) {
            (Some(l), Some(next), _) => same_stability(l, &next.points[0].stability),
            (_, _, Some(dense)) => runs[r]
                .points
                .last()
                .is_some_and(|q| same_stability(dense, &q.stability)),
            // A lookahead past the branch end cannot happen; no check is no agreement.
            _ => false,
        };
        if !ok {
            redone += 1;
            let i = starts[r];
            let end = (i + k).min(pts.len());
            let dense = SweepConfig {
                stability: StabilitySettings { track: false, ..st },
                ..cfg.clone()
            };
            runs[r] = analyse_run(sys, Piece::of(pts, i, end, false), &dense)?;
            // Its events are located again on the new exponents.
            for l in early.iter_mut().take(end.saturating_sub(1)).skip(i) {
                *l = None;
            }
        }
    }
    // The surviving early results, their errors in segment order.
    let mut located: Vec<Option<SegmentEvents>> = Vec::with_capacity(early.len());
    for e in early {
        located.push(e.transpose()?);
    }
    let continued = runs.iter().map(|r| r.continued).sum();
    let mut base: Vec<SweepPoint> = Vec::with_capacity(pts.len());
    // The tracks stay in their runs (point i is point i mod k of run i / k): only a few are
    // read, where an event is located.
    let mut tracks = Vec::with_capacity(runs.len());
    for r in runs {
        base.extend(r.points);
        tracks.push(r.tracks);
    }
    let track = |i: usize| &tracks[i / k][i % k];
    // The runs cover the branch point by point, in order (each analysis has its point).
    assert_eq!(
        base.len(),
        branch.points.len(),
        "a run per stretch of the branch"
    );
    for (q, p) in base.iter_mut().zip(branch.points.drain(..)) {
        q.point = p;
    }
    // Locate grazing points and non-fold stability changes between consecutive points (each
    // segment independently, so in parallel); an event whose location fails is counted (the
    // state change then falls between the two points).
    // Segments located while the branch was traced are done; the others (all, when the
    // branch was traced first) remain.
    let b = sys.model().b;
    let seg = |s: &mut Hbm, i: usize| events_between(s, &base[i], &base[i + 1], track(i), cfg);
    let between: Vec<usize> = (0..located.len())
        .filter(|&k| located[k].is_none())
        .filter(|&k| !events_to_locate(&base[k], &base[k + 1], b).is_empty())
        .collect();
    let found = for_each_index(sys, &between, cfg.parallel, seg)?;
    for (&k, f) in between.iter().zip(found) {
        located[k] = Some(f);
    }
    // The located events after their segments' first points (without any, the points as
    // they are).
    let unlocated = located
        .iter()
        .flatten()
        .map(|(_, missed)| missed)
        .sum::<usize>();
    let points = if located.iter().flatten().all(|(found, _)| found.is_empty()) {
        base
    } else {
        let mut points: Vec<SweepPoint> = Vec::with_capacity(base.len() + 16);
        let mut segments = located.into_iter();
        for a in base {
            points.push(a);
            if let Some(Some((found, _))) = segments.next() {
                points.extend(found);
            }
        }
        points
    };
    let mut r = summarise(
        points,
        &branch,
        sys.model(),
        *sys.form(),
        (cfg.omega_min, cfg.omega_max),
    );
    r.stats.unlocated_events = unlocated + branch.unlocated;
    r.stats.hill_continued = continued;
    r.stats.hill_runs_redone = redone;
    Ok(r)
}
