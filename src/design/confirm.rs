//! Confirmation in the time domain (docs/model.md §9, §12): a statement of the design layer is
//! checked by integrating the equations of motion from rest and from every harmonic-balance
//! solution at the Ω in question, and comparing the attractors reached with what harmonic
//! balance says. Inside a safe interval one period-1 impact-free orbit must be reached from
//! every start; just outside an unsafe end, the violation is shown where time integration can
//! show it (an impacting or a second attractor, a smaller margin) and said to rest on harmonic
//! balance only where it cannot (a fold's distance). A disagreement is reported, never hidden.

use super::safe_range::{End, SafeInterval, SafeRanges};
use super::safety::Constraint;
use super::scenarios::Scenario;
use super::{Band, Judge};
use crate::crosscheck::{same_orbit, Orbit};
use crate::hbm::{Form, Hbm};
use crate::impact::Impact;
use crate::model::{Model, Param};
use crate::response::{sweep, SweepConfig};
use crate::timedomain::{state_from_hbm, static_state, steady_state, SteadySettings};
use rayon::prelude::*;
use serde::Serialize;

/// A harmonic-balance solution at one Ω, as the check sees it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HbmSolution {
    pub stable: bool,
    pub lambda_min: f64,
    pub lambda_max: f64,
    pub impact: Impact,
}

/// An attractor reached by time integration, and from which starts.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Attractor {
    pub orbit: Orbit,
    pub impact: Impact,
    pub lambda_amp: f64,
    /// `rest`, or `hbm k` (the k-th harmonic-balance solution at this Ω).
    pub from: Vec<String>,
}

/// Time integration at one (b, scenario, Ω) from rest and from every harmonic-balance solution.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TimeCheck {
    pub b: f64,
    pub scenario: String,
    pub omega: f64,
    pub hbm: Vec<HbmSolution>,
    pub attractors: Vec<Attractor>,
    /// Integrations that failed (start: reason).
    pub failures: Vec<String>,
    /// Relative difference of the λ extremes of the attractor reached from the stable
    /// harmonic-balance solution, if there is one stable solution.
    pub rel_diff_hbm: Option<f64>,
}

impl TimeCheck {
    /// Every start reached the same period-1 orbit, without impact.
    pub fn single_impact_free(&self) -> bool {
        self.failures.is_empty()
            && self.attractors.len() == 1
            && self.attractors[0].orbit.period == Some(1)
            && self.attractors[0].impact == Impact::None
    }

    /// The attractors in words: "period-1, I = 0 (from rest, hbm 0)".
    pub fn describe(&self) -> String {
        let mut v: Vec<String> = self
            .attractors
            .iter()
            .map(|a| {
                format!(
                    "{}, I = {}, λ ∈ [{:.4}, {:.4}] (from {})",
                    a.orbit
                        .period
                        .map(|k| format!("period-{k}"))
                        .unwrap_or_else(|| "non-periodic".into()),
                    a.impact,
                    a.orbit.lambda_min,
                    a.orbit.lambda_max,
                    a.from.join(", ")
                )
            })
            .collect();
        v.extend(self.failures.iter().cloned());
        v.join("; ")
    }
}

/// The settings of the checks: the deciding form's sweep (over the band) and the integrator.
pub struct Checker<'a> {
    pub judge: &'a Judge,
    pub form: Form,
    pub time: SteadySettings,
}

impl Checker<'_> {
    /// Time checks of `model` at every Ω of `omegas` (one harmonic-balance sweep for all).
    pub fn at(&self, model: &Model, scenario: &str, omegas: &[f64]) -> Vec<TimeCheck> {
        let cfg = SweepConfig {
            form: self.form,
            ..self.judge.sweep.clone()
        };
        let resp = sweep(model, &cfg);
        omegas
            .par_iter()
            .map(|&w| {
                let mut check = TimeCheck {
                    b: model.b,
                    scenario: scenario.to_string(),
                    omega: w,
                    hbm: Vec::new(),
                    attractors: Vec::new(),
                    failures: Vec::new(),
                    rel_diff_hbm: None,
                };
                let mut starts = vec![("rest".to_string(), Some(static_state(model)))];
                match &resp {
                    Ok(r) => {
                        let mut sys = Hbm::new(model, &self.form);
                        for (k, s) in r.solutions_at(w).enumerate() {
                            let (lam, _) = r.solve(&mut sys, &s, w, &cfg.solver);
                            let (lmin, lmax) = sys.lambda_extremes(&lam);
                            check.hbm.push(HbmSolution {
                                stable: s.stable,
                                lambda_min: lmin,
                                lambda_max: lmax,
                                impact: Impact::classify(lmin, lmax, model.b),
                            });
                            let x = state_from_hbm(&sys.coordinates(&lam, w), w).ok();
                            starts.push((format!("hbm {k}"), x));
                        }
                    }
                    Err(e) => check.failures.push(format!("harmonic balance: {e}")),
                }
                self.integrate(model, &mut check, starts);
                check
            })
            .collect()
    }

    /// Integrate from every start, collect the distinct attractors, compare with the stable
    /// harmonic-balance solution.
    fn integrate(
        &self,
        model: &Model,
        check: &mut TimeCheck,
        starts: Vec<(String, Option<[f64; 14]>)>,
    ) {
        let w = check.omega;
        for (name, x) in starts {
            let Some(x) = x else {
                check.failures.push(format!("{name}: no initial state"));
                continue;
            };
            match steady_state(model, w, &x, &self.time) {
                Ok(s) => {
                    let orbit = Orbit::of(&s);
                    match check
                        .attractors
                        .iter_mut()
                        .find(|a| same_orbit(&a.orbit, &orbit))
                    {
                        Some(a) => a.from.push(name),
                        None => check.attractors.push(Attractor {
                            orbit,
                            impact: s.impact,
                            lambda_amp: s.lambda_amp,
                            from: vec![name],
                        }),
                    }
                }
                Err(e) => check.failures.push(format!("{name}: {e}")),
            }
        }
        let stable: Vec<usize> = (0..check.hbm.len())
            .filter(|&k| check.hbm[k].stable)
            .collect();
        if let [k] = stable[..] {
            let from = format!("hbm {k}");
            let h = &check.hbm[k];
            if let Some(a) = check.attractors.iter().find(|a| a.from.contains(&from)) {
                let scale = a.orbit.lambda_max.abs().max(a.orbit.lambda_min.abs());
                let d = (a.orbit.lambda_max - h.lambda_max)
                    .abs()
                    .max((a.orbit.lambda_min - h.lambda_min).abs());
                check.rel_diff_hbm = Some(d / scale.max(1e-300));
            }
        }
    }
}

/// What time integration says about an unsafe end.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "outcome", content = "detail")]
pub enum EndOutcome {
    /// Time integration shows the violation.
    Confirmed(String),
    /// Time integration cannot show this violation; it rests on harmonic balance.
    HarmonicBalanceOnly(String),
    /// Time integration contradicts harmonic balance.
    Disagreement(String),
}

/// The check of one unsafe end of a safe interval.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EndCheck {
    /// `lo` or `hi`.
    pub end: &'static str,
    pub b_outside: f64,
    pub scenario: String,
    pub constraint: Option<Constraint>,
    pub outcome: EndOutcome,
    pub check: Option<TimeCheck>,
}

/// The time-domain confirmation of one safe interval.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IntervalCheck {
    pub lo: f64,
    pub hi: f64,
    /// At both ends and the middle, every scenario, the band's check points.
    pub inside: Vec<TimeCheck>,
    pub ends: Vec<EndCheck>,
    /// Time integration agrees inside and shows no disagreement at the ends.
    pub agrees: bool,
    pub disagreements: Vec<String>,
}

impl Checker<'_> {
    /// Confirm every safe interval of `ranges` for the design `model` (b replaced), at the
    /// band's `points` check points.
    pub fn confirm(
        &self,
        ranges: &SafeRanges,
        model: &Model,
        band: &Band,
        points: usize,
    ) -> Vec<IntervalCheck> {
        ranges
            .safe
            .iter()
            .map(|s| self.interval(s, &ranges.scenarios, model, band, points))
            .collect()
    }

    fn interval(
        &self,
        s: &SafeInterval,
        scenarios: &[Scenario],
        model: &Model,
        band: &Band,
        points: usize,
    ) -> IntervalCheck {
        let omegas = band.points(points);
        let jobs: Vec<(f64, &Scenario)> = [s.lo, 0.5 * (s.lo + s.hi), s.hi]
            .into_iter()
            .flat_map(|b| scenarios.iter().map(move |sc| (b, sc)))
            .collect();
        let inside: Vec<TimeCheck> = jobs
            .par_iter()
            .flat_map_iter(|&(b, sc)| {
                self.at(&sc.apply(&model.with(Param::B, b)), &sc.name, &omegas)
            })
            .collect();
        let mut disagreements: Vec<String> = inside
            .iter()
            .filter(|c| !c.single_impact_free())
            .map(|c| {
                format!(
                    "inside the safe interval at b = {:.5}, Ω = {:.4} ({}): {}",
                    c.b,
                    c.omega,
                    c.scenario,
                    c.describe()
                )
            })
            .collect();
        let mut ends = Vec::new();
        for (name, end) in [("lo", &s.lo_end), ("hi", &s.hi_end)] {
            if let Some(e) = self.end(name, end, scenarios, model) {
                if let EndOutcome::Disagreement(d) = &e.outcome {
                    disagreements.push(format!(
                        "outside the {name} end at b = {:.5}: {d}",
                        e.b_outside
                    ));
                }
                ends.push(e);
            }
        }
        IntervalCheck {
            lo: s.lo,
            hi: s.hi,
            inside,
            ends,
            agrees: disagreements.is_empty(),
            disagreements,
        }
    }

    /// The check just outside an unsafe end (none for a design bound).
    fn end(
        &self,
        name: &'static str,
        end: &End,
        scenarios: &[Scenario],
        model: &Model,
    ) -> Option<EndCheck> {
        let End::Unsafe {
            scenario,
            b_outside,
            constraints,
            ..
        } = end
        else {
            return None;
        };
        let sc = &scenarios[*scenario];
        let m = sc.apply(&model.with(Param::B, *b_outside));
        let mut out = EndCheck {
            end: name,
            b_outside: *b_outside,
            scenario: sc.name.clone(),
            constraint: constraints.first().copied(),
            outcome: EndOutcome::HarmonicBalanceOnly("the harmonic-balance sweep failed".into()),
            check: None,
        };
        let Ok(j) = self.judge.judge(&m, self.form) else {
            return Some(out);
        };
        let (omega, what) = match out.constraint {
            None => return Some(out),
            Some(Constraint::FoldMarginMin) => {
                out.outcome = EndOutcome::HarmonicBalanceOnly(format!(
                    "a fold {:.6} from the band, below fold_margin_min; time integration \
                     cannot locate a fold",
                    j.metrics.fold_margin
                ));
                return Some(out);
            }
            Some(Constraint::BandState) => {
                let worst = j
                    .metrics
                    .band_states
                    .iter()
                    .filter(|(_, _, s)| s != "1/0")
                    .max_by(|a, b| (a.1 - a.0).total_cmp(&(b.1 - b.0)));
                match worst {
                    Some((a, c, s)) => (0.5 * (a + c), s.clone()),
                    None => return Some(out),
                }
            }
            Some(Constraint::ContactMarginMin) => (j.metrics.contact_omega, String::new()),
            Some(Constraint::PeakAmpMax) => (j.metrics.peak_omega, String::new()),
        };
        let check = self.at(&m, &sc.name, &[omega]).remove(0);
        out.outcome = self.judge_end(out.constraint, &check, &what, m.b);
        out.check = Some(check);
        Some(out)
    }

    /// Whether time integration shows the violated constraint at the check.
    fn judge_end(
        &self,
        c: Option<Constraint>,
        check: &TimeCheck,
        state: &str,
        b: f64,
    ) -> EndOutcome {
        let found = check.describe();
        let cons = &self.judge.constraints;
        match c {
            Some(Constraint::BandState) => {
                if check.single_impact_free() {
                    EndOutcome::Disagreement(format!(
                        "harmonic balance says {state} at Ω = {:.4}, time integration reaches only {found}",
                        check.omega
                    ))
                } else {
                    EndOutcome::Confirmed(format!("at Ω = {:.4}: {found}", check.omega))
                }
            }
            Some(Constraint::ContactMarginMin) => {
                let min = cons.contact_margin_min.unwrap_or(0.0);
                let margin = check
                    .attractors
                    .iter()
                    .map(|a| a.orbit.lambda_min - b)
                    .fold(f64::INFINITY, f64::min);
                if margin < min {
                    EndOutcome::Confirmed(format!(
                        "time-domain contact margin {margin:.4} < {min} at Ω = {:.4}",
                        check.omega
                    ))
                } else {
                    EndOutcome::Disagreement(format!(
                        "time-domain contact margin {margin:.4} >= {min} at Ω = {:.4}",
                        check.omega
                    ))
                }
            }
            Some(Constraint::PeakAmpMax) => {
                let max = cons.peak_amp_max.unwrap_or(f64::INFINITY);
                let amp = check
                    .attractors
                    .iter()
                    .map(|a| a.lambda_amp)
                    .fold(0.0, f64::max);
                if amp > max {
                    EndOutcome::Confirmed(format!("time-domain amplitude {amp:.4} > {max}"))
                } else {
                    EndOutcome::Disagreement(format!("time-domain amplitude {amp:.4} <= {max}"))
                }
            }
            _ => EndOutcome::HarmonicBalanceOnly(found),
        }
    }
}
