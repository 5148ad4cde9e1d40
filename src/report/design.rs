//! Outputs of the design layer (docs/model.md §12): `safe_range.json`, `report.json`,
//! `report.md`, the design pictures and the text summaries. Every number says which form
//! decided it: `decided_by` (the multi-harmonic form) or `proposed_by` (the search form).

use super::units::{BacklashUm, Units};
use super::{to_json, OutputError};
use crate::config::Problem;
use crate::design::confirm::{EndOutcome, IntervalCheck, TimeCheck};
use crate::design::optimise::{Candidate, Outcome, Status};
use crate::design::safe_range::{SafeInterval, SafeRanges};
use crate::design::{Band, Decision, DesignConfig, Judged};
use crate::hbm::Form;
use crate::model::Param;
use crate::units::scales::tidy;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// A form, as the reports name it.
#[derive(Serialize)]
struct FormName {
    method: &'static str,
    harmonics: usize,
}

fn form_name(f: &Form) -> FormName {
    FormName {
        method: f.name(),
        harmonics: f.harmonics(),
    }
}

/// A safe interval with its physical values.
#[derive(Serialize)]
struct IntervalReport<'a> {
    #[serde(flatten)]
    interval: &'a SafeInterval,
    lo_bounded_by: String,
    hi_bounded_by: String,
    backlash: Option<BacklashUm>,
}

/// The ranges with their physical values and their time-domain confirmation.
#[derive(Serialize)]
struct RangesReport<'a> {
    decided_by: FormName,
    b_range: (f64, f64),
    grid: usize,
    grid_spacing: f64,
    tol: f64,
    scenarios: Vec<&'a str>,
    /// Safe in every scenario.
    intervals: Vec<IntervalReport<'a>>,
    b_tolerance: f64,
    /// The nominal b whose tolerance band is safe in every scenario.
    robust: Vec<(f64, f64)>,
    robust_backlash: Vec<Option<BacklashUm>>,
    time_domain: &'a [IntervalCheck],
    /// The AGMA recommended range beside the safe ranges (physical pairs with a quality class).
    agma: Option<super::units::AgmaComparison>,
    evaluations: usize,
    failures: &'a [crate::design::safe_range::Failure],
    refined: &'a [crate::design::safe_range::Refined],
}

fn ranges_report<'a>(
    problem: &Problem,
    r: &'a SafeRanges,
    checks: &'a [IntervalCheck],
) -> RangesReport<'a> {
    let u = Units::of(problem);
    RangesReport {
        agma: agma_of(problem, r),
        decided_by: form_name(&r.decided_by),
        b_range: r.range,
        grid: r.grid,
        grid_spacing: r.grid_spacing,
        tol: r.tol,
        scenarios: r.scenarios.iter().map(|s| s.name.as_str()).collect(),
        intervals: r
            .safe
            .iter()
            .map(|s| IntervalReport {
                interval: s,
                lo_bounded_by: s.lo_end.describe(),
                hi_bounded_by: s.hi_end.describe(),
                backlash: u.b_range(s.lo, s.hi),
            })
            .collect(),
        b_tolerance: r.b_tolerance,
        robust: r.robust.iter().map(|i| (i.lo, i.hi)).collect(),
        robust_backlash: r.robust.iter().map(|i| u.b_range(i.lo, i.hi)).collect(),
        time_domain: checks,
        evaluations: r.evaluations,
        failures: &r.failures,
        refined: &r.refined,
    }
}

/// `safe_range.json` (fields in the README).
pub fn safe_range_json(
    problem: &Problem,
    band: &Band,
    dec: &Decision,
    elapsed_ms: f64,
) -> Result<String, OutputError> {
    #[derive(Serialize)]
    struct Report<'a> {
        problem: &'a str,
        band: Band,
        fpm: f64,
        torque_nm: Option<f64>,
        ranges: RangesReport<'a>,
        recommendation: Option<&'a crate::design::recommend::Recommendation>,
        /// The recommended design in physical units ([`design_physical`]).
        physical: Option<BTreeMap<&'static str, f64>>,
        binding: Option<&'a crate::design::recommend::Binding>,
        elapsed_ms: f64,
    }
    let u = Units::of(problem);
    let physical = dec
        .recommendation
        .as_ref()
        .and_then(|r| design_physical(problem, r.b, problem.model.fpm, dec.design.as_ref()));
    to_json(
        "safe_range.json",
        &Report {
            problem: &problem.name,
            band: *band,
            fpm: problem.model.fpm,
            torque_nm: u.0.map(|s| tidy(s.torque_of_fpm(problem.model.fpm))),
            ranges: ranges_report(problem, &dec.ranges, &dec.intervals),
            recommendation: dec.recommendation.as_ref(),
            physical,
            binding: dec.binding.as_ref(),
            elapsed_ms,
        },
    )
}

/// A design with backlash `b` at load `fpm` and its deciding-form metrics `judged` in the
/// designer's units, for a physical pair (`None` otherwise): backlash in µm, the torque, peak
/// amplitude and contact margin in µm at their pinion speeds, the peak and static mesh forces in
/// N and the dynamic factor K_v (docs/model.md §11.9).
pub fn design_physical(
    problem: &Problem,
    b: f64,
    fpm: f64,
    judged: Option<&crate::design::Judged>,
) -> Option<BTreeMap<&'static str, f64>> {
    let s = Units::of(problem).0?;
    let mut m = BTreeMap::new();
    m.insert("backlash_um", tidy(s.backlash_um_of_b(b)));
    m.insert("torque_nm", tidy(s.torque_of_fpm(fpm)));
    m.insert("static_mesh_force_n", s.newton_of(fpm));
    if let Some(j) = judged {
        let mt = &j.metrics;
        m.insert("peak_amp_um", s.um_of(mt.peak_amp));
        m.insert("peak_rpm", s.rpm_of(mt.peak_omega));
        m.insert("contact_margin_um", s.um_of(mt.contact_margin));
        m.insert("contact_rpm", s.rpm_of(mt.contact_omega));
        m.insert("peak_mesh_force_n", s.newton_of(mt.peak_mesh_force));
        if let Some(kv) = mt.dynamic_factor {
            m.insert("dynamic_factor", kv);
        }
    }
    Some(m)
}

/// [`design_physical`] in words, for the terminal and `report.md` (docs/model.md §11.9): "peak
/// λ amplitude 4.66 µm at 9000 rpm, contact margin 4.94 µm at 7042 rpm (on the line of action
/// at the mean cone), peak mesh force 7229 N against 4466 N static: K_v = 1.62".
pub fn design_physical_text(
    problem: &Problem,
    b: f64,
    fpm: f64,
    judged: &crate::design::Judged,
) -> Option<String> {
    let m = design_physical(problem, b, fpm, Some(judged))?;
    let v = |k: &str| m.get(k).copied().unwrap_or(f64::NAN);
    let kv = m
        .get("dynamic_factor")
        .map(|k| format!(": K_v = {k:.2}"))
        .unwrap_or_default();
    Some(format!(
        "peak λ amplitude {:.2} µm at {:.0} rpm, contact margin {:.2} µm at {:.0} rpm (on the \
         line of action at the mean cone), peak mesh force {:.0} N against {:.0} N static{kv}",
        v("peak_amp_um"),
        v("peak_rpm"),
        v("contact_margin_um"),
        v("contact_rpm"),
        v("peak_mesh_force_n"),
        v("static_mesh_force_n"),
    ))
}

/// The AGMA comparison of ranges.
pub fn agma_of(problem: &Problem, r: &SafeRanges) -> Option<super::units::AgmaComparison> {
    let safe: Vec<(f64, f64)> = r.safe.iter().map(|s| (s.lo, s.hi)).collect();
    let robust: Vec<(f64, f64)> = r.robust.iter().map(|s| (s.lo, s.hi)).collect();
    super::units::agma_comparison(problem, &safe, &robust)
}

/// The safe intervals and robust ranges in words.
pub fn ranges_text(problem: &Problem, dec: &Decision) -> String {
    let u = Units::of(problem);
    let r = &dec.ranges;
    let mut s = String::new();
    if r.safe.is_empty() {
        let _ = writeln!(s, "  no backlash in the range is safe in every scenario");
    }
    for (i, iv) in r.safe.iter().enumerate() {
        let check = dec.intervals.get(i);
        let _ = writeln!(
            s,
            "  safe b ∈ [{}, {}]: min contact margin {:.4}, min fold margin {:.4}, max peak λa {:.4}",
            u.b(iv.lo),
            u.b(iv.hi),
            iv.min_contact_margin,
            iv.min_fold_margin,
            iv.max_peak_amp
        );
        let _ = writeln!(s, "    from: {}", iv.lo_end.describe());
        let _ = writeln!(s, "    to:   {}", iv.hi_end.describe());
        if let Some(c) = check {
            let _ = writeln!(s, "    time integration: {}", interval_check_text(c));
        }
    }
    for iv in &r.robust {
        let _ = writeln!(
            s,
            "  robust (±{:.4} on b): b ∈ [{}, {}]",
            r.b_tolerance,
            u.b(iv.lo),
            u.b(iv.hi)
        );
    }
    if let Some(a) = agma_of(problem, r) {
        let _ = writeln!(s, "  {}", a.note);
    }
    if let Some(first) = r.refined.first() {
        let _ = writeln!(
            s,
            "  {} of {} sweeps stalled on {} AFT samples per period (a crease of the sampled \
             residual, first at Ω = {:.6}, b = {}) and were decided on a finer time grid",
            r.refined.len(),
            r.evaluations,
            first.samples,
            first.stalled_at,
            u.b(first.b)
        );
    }
    s
}

fn interval_check_text(c: &IntervalCheck) -> String {
    let inside = c.inside.iter().filter(|t| t.single_impact_free()).count();
    let ends: Vec<String> = c
        .ends
        .iter()
        .map(|e| {
            format!(
                "{} end {}",
                e.end,
                match &e.outcome {
                    EndOutcome::Confirmed(_) => "confirmed",
                    EndOutcome::HarmonicBalanceOnly(_) => "harmonic balance only",
                    EndOutcome::Disagreement(_) => "DISAGREES",
                }
            )
        })
        .collect();
    format!(
        "{inside} of {} checks inside reach one period-1 impact-free orbit{}{}",
        c.inside.len(),
        if ends.is_empty() {
            String::new()
        } else {
            format!("; {}", ends.join(", "))
        },
        if c.agrees {
            String::new()
        } else {
            format!(" — disagreements: {}", c.disagreements.join("; "))
        }
    )
}

/// The text printed by `gearopt safe-range`.
pub fn safe_range_text(problem: &Problem, band: &Band, dec: &Decision, elapsed_ms: f64) -> String {
    let u = Units::of(problem);
    let r = &dec.ranges;
    let mut s = format!(
        "gearopt safe-range: band Ω ∈ [{}, {}] at fpm = {}, b ∈ [{}, {}] ({} scenario(s), {} scan \
         points, ends to {:e}), decided by {} H = {}, {} sweeps in {:.0} ms\n",
        u.omega(band.omega_lo),
        u.omega(band.omega_hi),
        u.load(problem.model.fpm),
        u.b(r.range.0),
        u.b(r.range.1),
        r.scenarios.len(),
        r.grid,
        r.tol,
        r.decided_by.name(),
        r.decided_by.harmonics(),
        r.evaluations,
        elapsed_ms
    );
    s.push_str(&ranges_text(problem, dec));
    match (&dec.recommendation, &dec.binding) {
        (Some(rec), _) => {
            let _ = writeln!(s, "  recommended {}", rec.explanation);
            if let (Some(sc), Some(m)) = (u.0, u.measure()) {
                let _ = writeln!(
                    s,
                    "  recommended backlash {:.1} µm ({m}), robust range {:.1}–{:.1} µm",
                    sc.backlash_um_of_b(rec.b),
                    sc.backlash_um_of_b(rec.robust.0),
                    sc.backlash_um_of_b(rec.robust.1)
                );
            }
        }
        (None, Some(b)) => {
            let _ = writeln!(s, "  no recommendation: {}", b.explanation);
        }
        _ => {}
    }
    s
}

/// `report.json` of `gearopt optimise` (fields in the README).
pub fn report_json(
    problem: &Problem,
    band: &Band,
    d: &DesignConfig,
    out: &Outcome,
    elapsed_ms: f64,
) -> Result<String, OutputError> {
    #[derive(Serialize)]
    struct Report<'a> {
        problem: &'a str,
        status: Status,
        band: Band,
        decided_by: FormName,
        proposed_by: FormName,
        recommended: Option<BTreeMap<&'static str, f64>>,
        physical: Option<BTreeMap<&'static str, f64>>,
        /// Metrics of the design, decided by the multi-harmonic form (nominal scenario).
        metrics: Option<&'a Judged>,
        ranges: Option<RangesReport<'a>>,
        recommendation: Option<&'a crate::design::recommend::Recommendation>,
        binding: Option<&'a crate::design::recommend::Binding>,
        verification: Option<&'a [TimeCheck]>,
        verified: bool,
        notes: Option<&'a [String]>,
        candidates: &'a [Candidate],
        history: &'a [crate::design::search::HistoryEntry],
        search_sweeps: usize,
        decision_sweeps: usize,
        elapsed_ms: f64,
        design: &'a DesignConfig,
        model: &'a crate::model::Model,
    }
    let dec = out.decision.as_ref();
    let values = |x: &[f64]| -> BTreeMap<&'static str, f64> {
        d.variables
            .iter()
            .zip(x)
            .map(|(v, &xi)| (v.param.name(), xi))
            .collect()
    };
    let physical = out.recommended.as_ref().and_then(|x| {
        let value = |p: Param, default: f64| {
            d.variables
                .iter()
                .zip(x)
                .find(|(v, _)| v.param == p)
                .map_or(default, |(_, &xi)| xi)
        };
        design_physical(
            problem,
            value(Param::B, problem.model.b),
            value(Param::Fpm, problem.model.fpm),
            dec.and_then(|x| x.design.as_ref()),
        )
    });
    to_json(
        "report.json",
        &Report {
            problem: &problem.name,
            status: out.status,
            band: *band,
            decided_by: form_name(&d.deciding_form()),
            proposed_by: form_name(&d.form),
            recommended: out.recommended.as_deref().map(values),
            physical,
            metrics: dec.and_then(|x| x.design.as_ref()),
            ranges: dec.map(|x| ranges_report(problem, &x.ranges, &x.intervals)),
            recommendation: dec.and_then(|x| x.recommendation.as_ref()),
            binding: dec.and_then(|x| x.binding.as_ref()),
            verification: dec.map(|x| x.verification.as_slice()),
            verified: dec.is_some_and(|x| x.verified),
            notes: dec.map(|x| x.notes.as_slice()),
            candidates: &out.candidates,
            history: &out.history,
            search_sweeps: out.search_sweeps,
            decision_sweeps: out.decision_sweeps,
            elapsed_ms,
            design: d,
            model: &problem.model,
        },
    )
}

/// The text printed by `gearopt optimise`.
pub fn optimise_text(
    problem: &Problem,
    d: &DesignConfig,
    out: &Outcome,
    elapsed_ms: f64,
) -> String {
    let u = Units::of(problem);
    let mut s = format!(
        "gearopt optimise: {} after {} search sweeps ({} form) and {} deciding sweeps (AFT H = {}) in {:.1} s\n",
        match out.status {
            Status::Recommended => "recommended",
            Status::Unverified => "unverified",
            Status::Infeasible => "infeasible",
        },
        out.search_sweeps,
        d.form.name(),
        out.decision_sweeps,
        d.verify_harmonics,
        elapsed_ms / 1e3
    );
    let show = |x: &[f64]| {
        d.variables
            .iter()
            .zip(x)
            .map(|(v, &xi)| format!("{} = {}", v.param.name(), u.param(v.param, xi)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    if let Some(x) = &out.recommended {
        let _ = writeln!(s, "  recommended: {}", show(x));
    } else {
        let _ = writeln!(
            s,
            "  no design recommended; last candidate: {}",
            show(&out.design)
        );
    }
    if let Some(dec) = &out.decision {
        if let Some(j) = &dec.design {
            let m = &j.metrics;
            let _ = writeln!(
                s,
                "  metrics (AFT H = {}): peak λa {:.4} at Ω = {:.4}, contact margin {:.4}, fold margin {:.4}, band {}",
                d.verify_harmonics,
                m.peak_amp,
                m.peak_omega,
                m.contact_margin,
                m.fold_margin,
                if j.verdict.safe { "safe" } else { "not safe" }
            );
        }
        match (&dec.recommendation, &dec.binding) {
            (Some(r), _) => {
                let _ = writeln!(s, "  {}", r.explanation);
                if let (Some(sc), Some(m)) = (u.0, u.measure()) {
                    let fpm = d.model_at(&problem.model, &out.design).fpm;
                    let _ = writeln!(
                        s,
                        "  recommended backlash {:.1} µm ({m}) at {:.1} N·m, robust range {:.1}–{:.1} µm",
                        sc.backlash_um_of_b(r.b),
                        sc.torque_of_fpm(fpm),
                        sc.backlash_um_of_b(r.robust.0),
                        sc.backlash_um_of_b(r.robust.1)
                    );
                    if let Some(t) = dec
                        .design
                        .as_ref()
                        .and_then(|j| design_physical_text(problem, r.b, fpm, j))
                    {
                        let _ = writeln!(s, "  at the design: {t}");
                    }
                }
            }
            (None, Some(b)) => {
                let _ = writeln!(s, "  binding: {}", b.explanation);
            }
            _ => {}
        }
        let _ = writeln!(
            s,
            "  time integration of the design: {} of {} checks reach one period-1 impact-free orbit",
            dec.verification.iter().filter(|c| c.single_impact_free()).count(),
            dec.verification.len()
        );
        s.push_str(&ranges_text(problem, dec));
    }
    s
}
