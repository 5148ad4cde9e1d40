//! One branch serving several backlash values (docs/model.md §7.1). While λ stays above the
//! back flank (λ > −b), the equations see λ only through λ − b: the mesh force is
//! kh·max(λ − b, 0) and no other force acts on λ's mean. A solution for one b is then a
//! solution for every other b whose back flank it stays clear of, with its mean λ moved by the
//! change of b and the same Ω, stability, events and impact index. A row of a b plane can take
//! the branch of another row as far as that branch stays clear of its own back flank, and
//! needs to trace only the rest.

use super::summary::summarise;
use super::{sweep, sweep_from, FrequencyResponse, SweepConfig, SweepError, SweepStats};
use crate::continuation::{Branch, PointKind};
use crate::hbm::Hbm;
use crate::model::{Model, Param};

/// Least clearance from the back flank, relative to 1 + |λ_min − b| (λ in units of the nominal
/// backlash), for a branch point to be shared by another b: the points sample λ_min, and
/// between them the branch may come a little closer.
pub const BACK_FLANK_CLEARANCE: f64 = 0.05;

/// Least |dΩ/ds| at a restart: the restarted trace is oriented and normalised along Ω.
const MIN_RESTART_SLOPE: f64 = 0.01;

/// Fewest leading points worth sharing: a shorter shared part saves less than the restart.
const MIN_SHARED_POINTS: usize = 8;

/// Whether a point with λ_min − b = `reach` is clear of the back flank of backlash `b`.
fn clear(reach: f64, b: f64) -> bool {
    reach + 2.0 * b >= BACK_FLANK_CLEARANCE * (1.0 + reach.abs())
}

impl FrequencyResponse {
    /// How far the branch reaches towards the back flank: the least λ_min − b over its points
    /// (docs/model.md §7.1). The back flank is at λ_min − b = −2b.
    pub fn back_flank_reach(&self) -> f64 {
        self.points
            .iter()
            .map(|p| p.lambda_min - self.model.b)
            .fold(f64::INFINITY, f64::min)
    }

    /// How many leading points of this branch are also points of the branch for `model`
    /// (docs/model.md §7.1): 0 unless `model` differs from this response's model in b only;
    /// otherwise the points before the first one that comes within [`BACK_FLANK_CLEARANCE`] of
    /// either model's back flank.
    pub fn shared_points(&self, model: &Model) -> usize {
        if model.with(Param::B, self.model.b) != self.model {
            return 0;
        }
        let b = self.model.b.min(model.b);
        self.points
            .iter()
            .position(|p| !clear(p.lambda_min - self.model.b, b))
            .unwrap_or(self.points.len())
    }

    /// The first `n` points of this branch moved to `model`'s b: mean λ and λ extremes shifted
    /// by the change of b, everything else kept.
    fn shifted_points(&self, model: &Model, n: usize) -> Vec<super::SweepPoint> {
        let db = model.b - self.model.b;
        self.points[..n]
            .iter()
            .cloned()
            .map(|mut p| {
                p.point.y[0] += db;
                p.lambda_min += db;
                p.lambda_max += db;
                p
            })
            .collect()
    }

    /// The same branch for `model` when all of it is shared ([`Self::shared_points`]).
    pub fn with_backlash(&self, model: &Model) -> Option<FrequencyResponse> {
        (self.shared_points(model) == self.points.len()).then(|| {
            let mut r = self.clone();
            r.points = self.shifted_points(model, self.points.len());
            r.model = model.clone();
            r
        })
    }
}

/// The frequency response of `model` (as [`sweep`] traces it), taking from `reference` — the
/// branch of a model that differs in b only, traced by [`sweep`] with the same `cfg` — the
/// part it shares (docs/model.md §7.1) and tracing only the rest, from the last shared regular
/// point on. Returns the response and how many of its points were taken from `reference` (not
/// computed). Where too little is shared, the rest cannot be traced from there, or `reference`
/// was traced on a finer AFT grid after a stall, the whole branch is traced by [`sweep`].
pub fn sweep_sharing(
    model: &Model,
    cfg: &SweepConfig,
    reference: &FrequencyResponse,
) -> Result<(FrequencyResponse, usize), SweepError> {
    if reference.form != cfg.form {
        return sweep(model, cfg).map(|r| (r, 0));
    }
    if let Some(mut r) = reference.with_backlash(model) {
        // Nothing was computed for this response.
        let n = r.points.len();
        r.stats = SweepStats {
            points: n,
            hill_inconsistent: r.stats.hill_inconsistent,
            ..SweepStats::default()
        };
        return Ok((r, n));
    }
    let n = reference.shared_points(model);
    // The restart: the last regular point before the first unshared one but one (its segment
    // to the next point is shared at both ends), where the branch runs clearly in Ω.
    let pts = &reference.points;
    let restart = (MIN_SHARED_POINTS..n.saturating_sub(1)).rev().find(|&j| {
        let p = &pts[j].point;
        let dim = p.y.len() - 1;
        p.kind == PointKind::Regular
            && pts[j].event.is_none()
            && p.tangent[dim].abs() > MIN_RESTART_SLOPE
    });
    let Some(j) = restart else {
        return sweep(model, cfg).map(|r| (r, 0));
    };
    let mut shared = reference.shifted_points(model, j + 1);
    let start = shared.pop().expect("j + 1 >= 1 shared points");
    let dim = start.point.y.len() - 1;
    let mut sys = Hbm::new(model, &cfg.form);
    // The restarted trace begins with the step the reference took there.
    let mut rest_cfg = cfg.clone();
    rest_cfg.continuation.ds = (pts[j + 1].point.s - pts[j].point.s)
        .abs()
        .clamp(cfg.continuation.ds_min, cfg.continuation.ds_max);
    let direction = start.point.tangent[dim].signum();
    let rest = match sweep_from(
        &mut sys,
        start.point.x(),
        start.omega(),
        direction,
        &rest_cfg,
    ) {
        Ok(r) => r,
        // A failure (a stall on the sampled residual among them) is the whole sweep's to
        // handle and to report.
        Err(_) => return sweep(model, cfg).map(|r| (r, 0)),
    };
    let n_shared = shared.len();
    let (stats, closed) = (rest.stats, rest.closed);
    let s0 = start.point.s;
    shared.extend(rest.points.into_iter().map(|mut p| {
        p.point.s += s0;
        p
    }));
    let branch = Branch {
        points: Vec::new(),
        steps: stats.steps,
        rejected: stats.rejected_steps,
        iterations: stats.corrector_iterations,
        evaluations: stats.evaluations,
        kinks: 0,
        closed,
        unlocated: 0,
    };
    let mut r = summarise(
        shared,
        &branch,
        model,
        cfg.form,
        (cfg.omega_min, cfg.omega_max),
    );
    r.stats.unlocated_events = stats.unlocated_events;
    r.stats.hill_continued = stats.hill_continued;
    r.stats.hill_runs_redone = stats.hill_runs_redone;
    Ok((r, n_shared))
}
