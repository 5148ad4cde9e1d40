//! Design metrics read off a frequency response over the operating band (docs/model.md §12):
//! peak amplitude, jump and impact widths, the smooth margins (contact, fold) and the band
//! state, and the objective built from them.

use super::{Band, Weights};
use crate::hbm::mesh_force_range;
use crate::impact::Impact;
use crate::model::Model;
use crate::response::{
    interval_states, segment_stable, sweep, FrequencyResponse, RefinedSamples, SweepConfig,
    SweepError,
};
use serde::Serialize;

/// Design metrics of one frequency response over the band (docs/model.md §4–6, §12).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Metrics {
    /// Largest λ amplitude of any stable solution in the band.
    pub peak_amp: f64,
    pub peak_omega: f64,
    /// Ω-length in the band where the response is multi-valued (between fold pairs).
    pub jump_width: f64,
    /// Largest impact index of a stable solution in the band (F counts as 2).
    pub impact_max: u8,
    /// Ω-length in the band where a stable solution has impact index ≥ 1.
    pub impact_width: f64,
    /// min over the band of (λmin − b) over the stable solutions (> 0: teeth never separate).
    pub contact_margin: f64,
    /// Where the contact margin is smallest.
    pub contact_omega: f64,
    /// Signed Ω-distance from the band to the nearest fold (> 0: no fold in the band). Without
    /// any fold in the swept range: the distance to the nearer end of that range.
    pub fold_margin: f64,
    /// Largest mesh force p(τ) of a stable solution in the band (at the branch points), and
    /// the dynamic factor K_v = that / fpm (`None` without static load).
    pub peak_mesh_force: f64,
    pub dynamic_factor: Option<f64>,
    /// The whole band is `1/0`.
    pub band_safe: bool,
    /// Ω-length of the band that is not `1/0`.
    pub unsafe_width: f64,
    /// The states present in the band with their Ω-intervals.
    pub band_states: Vec<(f64, f64, String)>,
    /// Set when the sweep stalled on the configured AFT time grid and was traced on a finer
    /// one (docs/model.md §4.5).
    pub refined_samples: Option<RefinedSamples>,
}

/// Metrics of `r` over `band`.
pub fn metrics_of(r: &FrequencyResponse, band: &Band) -> Metrics {
    let range = r.omega_range;
    let pts = &r.points;
    let Extremes {
        peak,
        peak_w,
        margin,
        margin_w,
        imax,
    } = band_extremes(r, band);
    let jump_width = union_overlap(r.jumps.iter().map(|j| (j.omega_lo, j.omega_hi)), band);
    let impact_width = union_overlap(
        r.impacts
            .iter()
            .filter(|i| i.stable && i.index.impacts())
            .map(|i| (i.omega_lo, i.omega_hi)),
        band,
    );
    let fold_margin = r
        .folds
        .iter()
        .map(|f| signed_distance(f.omega, band))
        .fold(None, |m: Option<f64>, d| Some(m.map_or(d, |m| m.min(d))))
        .unwrap_or_else(|| (band.omega_lo - range.0).min(range.1 - band.omega_hi));
    let peak_mesh_force = pts
        .iter()
        .filter(|q| q.stable && q.omega() >= band.omega_lo && q.omega() <= band.omega_hi)
        .map(|q| mesh_force_range(&r.model, q.lambda(), q.omega()).1)
        .fold(0.0, f64::max);
    let states = interval_states(std::slice::from_ref(r), band.omega_lo, band.omega_hi);
    // (Summed from +0: an empty float sum is −0, which would print as "-0".)
    let unsafe_width: f64 = states
        .iter()
        .filter(|(_, _, s)| !s.is_safe())
        .map(|(a, c, _)| c - a)
        .fold(0.0, |acc, w| acc + w);
    Metrics {
        peak_amp: peak,
        peak_omega: peak_w,
        jump_width,
        impact_max: imax,
        impact_width,
        contact_margin: margin,
        contact_omega: margin_w,
        fold_margin,
        peak_mesh_force,
        dynamic_factor: (r.model.fpm > 0.0).then(|| peak_mesh_force / r.model.fpm),
        band_safe: states.iter().all(|(_, _, s)| s.is_safe()),
        unsafe_width,
        band_states: states
            .into_iter()
            .map(|(a, c, s)| (a, c, s.label()))
            .collect(),
        refined_samples: r.stats.refined_samples,
    }
}

/// The extremes of the stable solutions over the band: peak amplitude, smallest contact
/// margin (λmin − b), each with its Ω, and the largest impact index.
struct Extremes {
    peak: f64,
    peak_w: f64,
    margin: f64,
    margin_w: f64,
    imax: u8,
}

/// [`Extremes`] of `r` over `band`: linear along each stable segment (so at the segment ends
/// clipped to the band), refined by a parabola at interior extrema of regular points.
fn band_extremes(r: &FrequencyResponse, band: &Band) -> Extremes {
    let b = r.b();
    let pts = &r.points;
    let (mut peak, mut peak_w) = (f64::NEG_INFINITY, band.omega_lo);
    let (mut margin, mut margin_w) = (f64::INFINITY, band.omega_lo);
    let mut imax = 0u8;
    let mut consider = |w: f64, amp: f64, lmin: f64, imp: Impact| {
        if amp > peak {
            peak = amp;
            peak_w = w;
        }
        if lmin - b < margin {
            margin = lmin - b;
            margin_w = w;
        }
        imax = imax.max(imp.index().unwrap_or(2));
    };
    for k in 0..pts.len().saturating_sub(1) {
        let (a, c) = (&pts[k], &pts[k + 1]);
        if !segment_stable(a, c) {
            continue;
        }
        let (wa, wc) = (a.omega(), c.omega());
        if wa.max(wc) < band.omega_lo || wa.min(wc) > band.omega_hi || wa == wc {
            continue;
        }
        // The segment's part inside the band; linear quantities peak at its ends.
        let at = |w: f64| {
            let t = ((w - wa) / (wc - wa)).clamp(0.0, 1.0);
            let l = |u: f64, v: f64| u + t * (v - u);
            (
                l(a.omega(), c.omega()),
                l(a.lambda_amp(), c.lambda_amp()),
                l(a.lambda_min, c.lambda_min),
                l(a.lambda_max, c.lambda_max),
            )
        };
        for w in [
            wa.clamp(band.omega_lo, band.omega_hi),
            wc.clamp(band.omega_lo, band.omega_hi),
        ] {
            let (w, amp, lmin, lmax) = at(w);
            consider(w, amp, lmin, Impact::classify(lmin, lmax, b));
        }
    }
    // Interior extrema of the amplitude and of λmin at regular points: refine by a parabola
    // through the neighbours along the arc length (smooth metrics for finite differences).
    for k in 1..pts.len().saturating_sub(1) {
        let (p0, p1, p2) = (&pts[k - 1], &pts[k], &pts[k + 1]);
        let w = p1.omega();
        let inside = |q: &crate::response::SweepPoint| {
            q.omega() >= band.omega_lo && q.omega() <= band.omega_hi
        };
        if !(p1.stable && p0.stable && p2.stable && inside(p0) && inside(p1) && inside(p2)) {
            continue;
        }
        let s = [p0.point.s, p1.point.s, p2.point.s];
        let a = [p0.lambda_amp(), p1.lambda_amp(), p2.lambda_amp()];
        if a[1] >= a[0] && a[1] >= a[2] {
            let v = parabola_extremum(s, a);
            if v > peak {
                peak = v;
                peak_w = w;
            }
        }
        let m = [p0.lambda_min, p1.lambda_min, p2.lambda_min];
        if m[1] <= m[0] && m[1] <= m[2] {
            let v = parabola_extremum(s, m) - b;
            if v < margin {
                margin = v;
                margin_w = w;
            }
        }
    }
    if !peak.is_finite() {
        // No stable solution in the band at all.
        peak = 0.0;
    }
    if !margin.is_finite() {
        margin = -b;
    }
    Extremes {
        peak,
        peak_w,
        margin,
        margin_w,
        imax,
    }
}

/// Extreme value of the parabola through three points (the middle value if degenerate).
fn parabola_extremum(s: [f64; 3], v: [f64; 3]) -> f64 {
    let (h1, h2) = (s[1] - s[0], s[2] - s[1]);
    if h1 <= 0.0 || h2 <= 0.0 {
        return v[1];
    }
    // Derivatives of the interpolating parabola at s[1].
    let d1 = (v[1] - v[0]) / h1;
    let d2 = (v[2] - v[1]) / h2;
    let curv = 2.0 * (d2 - d1) / (h1 + h2);
    let slope = (d1 * h2 + d2 * h1) / (h1 + h2);
    if curv == 0.0 {
        return v[1];
    }
    let t = (-slope / curv).clamp(-h1, h2);
    v[1] + slope * t + 0.5 * curv * t * t
}

/// Ω-distance from the band (negative inside: minus the distance to the nearer band edge).
fn signed_distance(w: f64, band: &Band) -> f64 {
    if w < band.omega_lo {
        band.omega_lo - w
    } else if w > band.omega_hi {
        w - band.omega_hi
    } else {
        -(w - band.omega_lo).min(band.omega_hi - w)
    }
}

/// Length of (∪ intervals) ∩ band.
fn union_overlap(iv: impl Iterator<Item = (f64, f64)>, band: &Band) -> f64 {
    let mut v: Vec<(f64, f64)> = iv.collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut total = 0.0;
    let mut cur: Option<(f64, f64)> = None;
    for (a, b) in v {
        match cur {
            Some((ca, cb)) if a <= cb => cur = Some((ca, cb.max(b))),
            _ => {
                if let Some((ca, cb)) = cur {
                    total += band.overlap(ca, cb);
                }
                cur = Some((a, b));
            }
        }
    }
    if let Some((ca, cb)) = cur {
        total += band.overlap(ca, cb);
    }
    total
}

/// Sweep `model` and read its metrics over the band.
pub fn metrics(model: &Model, cfg: &SweepConfig, band: &Band) -> Result<Metrics, SweepError> {
    Ok(metrics_of(&sweep(model, cfg)?, band))
}

/// The objective `w·(peak_amp, jump_width, impact_width)`.
pub fn objective(m: &Metrics, w: &Weights) -> f64 {
    w.peak_amp * m.peak_amp + w.jump_width * m.jump_width + w.impact_width * m.impact_width
}

impl Metrics {
    /// The worst of several responses, metric by metric (the scenarios of a tolerance box):
    /// the largest peak, jump and impact widths and unsafe width, the smallest margins; the
    /// band is safe only if it is safe in all. The states and the peak's Ω are the worst
    /// response's by unsafe width, then by peak.
    pub fn worst(all: &[Metrics]) -> Option<Metrics> {
        let first = all.first()?;
        let mut w = all
            .iter()
            .max_by(|a, b| {
                a.unsafe_width
                    .total_cmp(&b.unsafe_width)
                    .then(a.peak_amp.total_cmp(&b.peak_amp))
            })
            .unwrap_or(first)
            .clone();
        for m in all {
            w.peak_amp = w.peak_amp.max(m.peak_amp);
            w.jump_width = w.jump_width.max(m.jump_width);
            w.impact_max = w.impact_max.max(m.impact_max);
            w.impact_width = w.impact_width.max(m.impact_width);
            w.contact_margin = w.contact_margin.min(m.contact_margin);
            w.fold_margin = w.fold_margin.min(m.fold_margin);
            w.peak_mesh_force = w.peak_mesh_force.max(m.peak_mesh_force);
            w.dynamic_factor = match (w.dynamic_factor, m.dynamic_factor) {
                (Some(a), Some(b)) => Some(a.max(b)),
                (a, b) => a.or(b),
            };
            w.band_safe &= m.band_safe;
            w.unsafe_width = w.unsafe_width.max(m.unsafe_width);
        }
        Some(w)
    }
}
