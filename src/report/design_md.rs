//! `report.md` of `gearopt optimise` and its pictures (docs/model.md §12): a report a designer
//! reads — the recommendation and why, the decided metrics, the safe and robust backlash
//! ranges, the time-domain confirmation, the search's proposals, the pictures.

use super::map::map_plot_data;
use super::response::sweep_plot_data;
use super::units::Units;
use super::OutputError;
use crate::config::Problem;
use crate::design::confirm::{EndOutcome, TimeCheck};
use crate::design::optimise::{Outcome, Status};
use crate::design::pictures::{Chart, Pictures};
use crate::design::{Band, Decision, DesignConfig};
use crate::plot::{map_plot, map_png, sweep_plot, MapPlot, MarkedPoint, Overlay, Rect};
use std::fmt::Write as _;

/// The file names of the design pictures (their own names, so that no other command's
/// outputs are overwritten).
pub const RESPONSE: &str = "design_response";
pub const MAP: &str = "design_map.png";
pub const CHART: &str = "design_chart.png";

/// `report.md`.
pub fn report_md(
    problem: &Problem,
    band: &Band,
    d: &DesignConfig,
    out: &Outcome,
    pictures: &[String],
    elapsed_ms: f64,
) -> String {
    let u = Units::of(problem);
    let mut s = String::new();
    let _ = writeln!(s, "# gearopt design report: {}\n", problem.name);
    let _ = writeln!(
        s,
        "Operating band Ω ∈ [{}, {}]. Every number below is decided by the multi-harmonic \
         form (AFT, H = {}) and confirmed by time integration unless it is marked as the \
         search's proposal (the {} form, H = {}); {} search sweeps and {} deciding sweeps in \
         {:.1} s.\n",
        u.omega(band.omega_lo),
        u.omega(band.omega_hi),
        d.verify_harmonics,
        d.form.name(),
        d.form.harmonics(),
        out.search_sweeps,
        out.decision_sweeps,
        elapsed_ms / 1e3
    );
    recommendation_md(&mut s, d, out, u);
    if let Some(dec) = &out.decision {
        let physical = dec.design.as_ref().and_then(|j| {
            let b = dec.recommendation.as_ref()?.b;
            let fpm = d.model_at(&problem.model, &out.design).fpm;
            super::design::design_physical_text(problem, b, fpm, j)
        });
        metrics_md(&mut s, dec, d, band, physical);
        ranges_md(&mut s, dec, u);
        if let Some(a) = super::design::agma_of(problem, &dec.ranges) {
            let _ = writeln!(s, "\n### Beside the AGMA rule of thumb\n\n{}", a.note);
        }
        scenarios_md(&mut s, dec);
        verification_md(&mut s, dec, d, u);
    }
    candidates_md(&mut s, d, out, u);
    if !pictures.is_empty() {
        pictures_md(&mut s, pictures);
    }
    let _ = writeln!(
        s,
        "\n## Notes\n\nThe first-order method misjudges impacting resonances (docs/model.md §9): \
         it proposes, the multi-harmonic form decides, time integration confirms. The \
         recommended backlash follows a fixed rule (docs/model.md §12): {}.",
        crate::design::recommend::rule()
    );
    s
}

fn recommendation_md(s: &mut String, d: &DesignConfig, out: &Outcome, u: Units) {
    let _ = match out.status {
        Status::Recommended => writeln!(s, "## Recommendation\n"),
        Status::Unverified => writeln!(
            s,
            "## No verified design\n\nA robust backlash was found, but time integration did \
             not confirm the design; do not use it without further analysis.\n"
        ),
        Status::Infeasible => writeln!(s, "## No design meets the constraints\n"),
    };
    let _ = writeln!(s, "| variable | value | bounds |\n|---|---|---|");
    for (v, x) in d.variables.iter().zip(&out.design) {
        let _ = writeln!(
            s,
            "| {} | {} | [{}, {}] |",
            v.param.name(),
            u.param(v.param, *x),
            u.param(v.param, v.lower),
            u.param(v.param, v.upper)
        );
    }
    if let Some(dec) = &out.decision {
        if let Some(r) = &dec.recommendation {
            let _ = writeln!(s, "\n**{}.**\n\nRule: {}.", r.explanation, r.rule);
            for a in &r.alternatives {
                let _ = writeln!(
                    s,
                    "\nNot chosen: b ∈ [{:.5}, {:.5}] ({}).",
                    a.lo, a.hi, a.why_not
                );
            }
        }
        if let Some(b) = &dec.binding {
            let _ = writeln!(s, "\nBinding: **{}**.", b.explanation);
        }
    }
}

/// The design's metrics; `physical`: the same in the designer's units (a physical pair).
fn metrics_md(
    s: &mut String,
    dec: &Decision,
    d: &DesignConfig,
    band: &Band,
    physical: Option<String>,
) {
    let Some(j) = &dec.design else { return };
    let m = &j.metrics;
    let _ = writeln!(
        s,
        "\n### Metrics of the design (decided by AFT, H = {}, nominal scenario)\n",
        d.verify_harmonics
    );
    let _ = writeln!(s, "| metric | value |\n|---|---|");
    let _ = writeln!(
        s,
        "| peak λ amplitude (stable) | {:.5} at Ω = {:.4} |",
        m.peak_amp, m.peak_omega
    );
    let _ = writeln!(s, "| jump width in band | {:.5} |", m.jump_width);
    let _ = writeln!(
        s,
        "| impact width in band / max index | {:.5} / {} |",
        m.impact_width, m.impact_max
    );
    let _ = writeln!(
        s,
        "| contact margin min(λmin − b) | {:.5} at Ω = {:.4} |",
        m.contact_margin, m.contact_omega
    );
    let _ = writeln!(s, "| fold margin | {:.5} |", m.fold_margin);
    let _ = writeln!(
        s,
        "| band states | {} |",
        m.band_states
            .iter()
            .map(|(a, b, l)| format!("{l} on [{a:.4}, {b:.4}]"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        s,
        "| verdict | {} |",
        if j.verdict.safe {
            "safe (every constraint met)".to_string()
        } else {
            format!("not safe: {}", j.verdict.describe(band, m))
        }
    );
    if let Some(t) = physical {
        let _ = writeln!(s, "\nIn the designer's units: {t}.");
    }
}

fn ranges_md(s: &mut String, dec: &Decision, u: Units) {
    let r = &dec.ranges;
    let _ = writeln!(
        s,
        "\n## Safe backlash ranges (AFT, H = {}, every scenario)\n",
        r.decided_by.harmonics()
    );
    if r.safe.is_empty() {
        let _ = writeln!(
            s,
            "None: no backlash in [{}, {}] is safe in every scenario.",
            r.range.0, r.range.1
        );
    } else {
        let _ = writeln!(
            s,
            "| b from | b to | bounded below by | bounded above by | min contact margin | min fold margin | time domain |\n|---|---|---|---|---|---|---|"
        );
        for (i, iv) in r.safe.iter().enumerate() {
            let td = dec
                .intervals
                .get(i)
                .map(|c| if c.agrees { "agrees" } else { "DISAGREES" })
                .unwrap_or("—");
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {:.4} | {:.4} | {td} |",
                u.b(iv.lo),
                u.b(iv.hi),
                iv.lo_end.describe(),
                iv.hi_end.describe(),
                iv.min_contact_margin,
                iv.min_fold_margin
            );
        }
    }
    if r.b_tolerance > 0.0 {
        let _ = writeln!(
            s,
            "\nRobust ranges (the whole tolerance band b ± {} safe in every scenario): {}.",
            u.b(r.b_tolerance),
            if r.robust.is_empty() {
                "none".to_string()
            } else {
                r.robust
                    .iter()
                    .map(|i| format!("[{}, {}]", u.b(i.lo), u.b(i.hi)))
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        );
    }
    let _ = writeln!(
        s,
        "\nEnds located by bisection to {:e} on a scan of {} points (spacing {:.4}); {} sweeps. \
         An interval narrower than the spacing can be missed.",
        r.tol, r.grid, r.grid_spacing, r.evaluations
    );
    if !r.refined.is_empty() {
        let at: Vec<String> = r
            .refined
            .iter()
            .map(|f| {
                format!(
                    "b = {:.5} ({}, stalled at Ω = {:.6})",
                    f.b, f.scenario, f.stalled_at
                )
            })
            .collect();
        let _ = writeln!(
            s,
            "
{} of these sweeps stalled on {} AFT samples per period (a crease of the sampled \
             residual, docs/model.md §4.5) and were decided on a finer time grid: {}.",
            r.refined.len(),
            r.refined[0].samples,
            at.join(", ")
        );
    }
    for c in &dec.intervals {
        for e in &c.ends {
            let (kind, text) = match &e.outcome {
                EndOutcome::Confirmed(t) => ("confirmed by time integration", t),
                EndOutcome::HarmonicBalanceOnly(t) => ("harmonic balance only", t),
                EndOutcome::Disagreement(t) => ("**time integration disagrees**", t),
            };
            let _ = writeln!(
                s,
                "\nJust outside the {} end (b = {:.5}, {}): {kind} — {text}.",
                e.end, e.b_outside, e.scenario
            );
        }
    }
}

fn scenarios_md(s: &mut String, dec: &Decision) {
    let sc = &dec.ranges.scenarios;
    let _ =
        writeln!(
        s,
        "\n### Scenarios checked\n\n{} scenario(s): {}. The nominal design and every corner of \
         the tolerance box are checked; the band state and the margins respond monotonically \
         to the scattered parameters over usual tolerance widths, so the worst case lies at a \
         corner — a resonance that enters the band inside the box could be missed.",
        sc.len(),
        sc.iter().map(|x| x.name.as_str()).collect::<Vec<_>>().join("; ")
    );
}

fn verification_md(s: &mut String, dec: &Decision, d: &DesignConfig, u: Units) {
    if dec.verification.is_empty() {
        return;
    }
    let _ = writeln!(
        s,
        "\n## Time-domain confirmation of the design\n\nAt {} band points in every scenario, \
         from rest and from every AFT H = {} solution: **{}**.\n",
        d.verify_points,
        d.verify_harmonics,
        if dec.verified {
            "one period-1 impact-free orbit everywhere, agreeing with harmonic balance"
        } else {
            "not confirmed"
        }
    );
    let _ = writeln!(
        s,
        "| scenario | Ω | attractors | rel. diff. to AFT | pass |\n|---|---|---|---|---|"
    );
    for c in &dec.verification {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} |",
            c.scenario,
            u.omega(c.omega),
            c.describe(),
            c.rel_diff_hbm
                .map(|r| format!("{r:.1e}"))
                .unwrap_or_else(|| "—".into()),
            if check_passes(c) { "yes" } else { "no" }
        );
    }
}

fn check_passes(c: &TimeCheck) -> bool {
    c.single_impact_free()
        && c.rel_diff_hbm
            .is_none_or(|r| r < crate::design::decide::HBM_AGREEMENT)
}

fn candidates_md(s: &mut String, d: &DesignConfig, out: &Outcome, u: Units) {
    let _ = writeln!(
        s,
        "\n## Search (proposals, {} form)\n\n| candidate | proposed | search objective | decision |\n|---|---|---|---|",
        d.form.name()
    );
    for (k, c) in out.candidates.iter().enumerate() {
        let x = d
            .variables
            .iter()
            .zip(&c.proposal.x)
            .map(|(v, xi)| format!("{} = {}", v.param.name(), u.param(v.param, *xi)))
            .collect::<Vec<_>>()
            .join(", ");
        let _ = writeln!(
            s,
            "| {} | {x} | {:.5} | {:?}: {} |",
            k + 1,
            c.proposal.objective,
            c.status,
            c.note
        );
    }
}

fn pictures_md(s: &mut String, pictures: &[String]) {
    let _ = writeln!(s, "\n## Pictures\n");
    for p in pictures {
        let caption = if p.starts_with(RESPONSE) {
            "Frequency response of the design (AFT; the search form's amplitude dashed), \
             operating band shaded"
        } else if p == MAP {
            "Ω × b plane at the design load (AFT), band, robust safe backlash and design marked"
        } else {
            "b × load chart of the verdict (AFT), tolerance box and design marked"
        };
        if p.ends_with(".png") {
            let _ = writeln!(s, "{caption}:\n\n![{p}]({p})\n");
        }
    }
}

/// The design pictures as (file name, bytes).
pub fn design_pictures(
    problem: &Problem,
    band: &Band,
    out: &Outcome,
    pictures: &Pictures,
) -> Result<Vec<(String, Vec<u8>)>, OutputError> {
    let plot_err = |what: &str| {
        let what = what.to_string();
        move |e| OutputError::Plot { what, source: e }
    };
    let mut files = Vec::new();
    let p = pictures;
    let u = Units::of(problem);
    let design_b = out
        .decision
        .as_ref()
        .and_then(|d| d.recommendation.as_ref())
        .map(|r| r.b);
    let ranges = out.decision.as_ref().map(|d| &d.ranges);
    if let Some(r) = &p.response {
        let title = format!(
            "design response ({}, H = {}): {}",
            r.form.name(),
            r.form.harmonics(),
            r.model.describe_except(None)
        );
        let mut data = sweep_plot_data(r, title, Some((band.omega_lo, band.omega_hi)));
        if let Some(q) = &p.proposal_response {
            data.overlays.push(Overlay {
                label: format!("{} (search form) λ amplitude, dashed", q.form.name()),
                points: sweep_plot_data(q, String::new(), None).points,
            });
        }
        u.sweep_plot(&mut data);
        let (png, svg) = sweep_plot(&data, 1200, 800).map_err(plot_err("design_response.png"))?;
        files.push((format!("{RESPONSE}.png"), png));
        files.push((format!("{RESPONSE}.svg"), svg.into_bytes()));
    }
    if let Some(m) = &p.map {
        let mut mp = map_plot_data(
            m,
            "Ω (mesh frequency / natural frequency)",
            "b",
            format!(
                "n/I over Ω × b (AFT) at {}",
                p.model.describe_except(Some(crate::model::Param::B))
            ),
        );
        mp.band = Some((band.omega_lo, band.omega_hi));
        mp.marked = design_b.map(|b| MarkedPoint {
            x: 0.5 * (band.omega_lo + band.omega_hi),
            y: b,
            text: format!("design b = {}", u.b(b)),
        });
        let x = (m.xs[0], m.xs[m.xs.len() - 1]);
        for r in ranges.iter().flat_map(|r| r.robust.iter()) {
            mp.rects.push(Rect {
                x,
                y: (r.lo, r.hi),
                label: match u.b_range(r.lo, r.hi) {
                    Some(um) => format!(
                        "robust safe b ∈ [{:.4}, {:.4}] ({:.1}–{:.1} µm)",
                        r.lo, r.hi, um.lo_um, um.hi_um
                    ),
                    None => format!("robust safe b ∈ [{:.4}, {:.4}]", r.lo, r.hi),
                },
            });
        }
        u.map_plot(&mut mp, crate::model::Param::B);
        files.push((
            MAP.to_string(),
            map_png(&mp, 1200, 900).map_err(plot_err(MAP))?,
        ));
    }
    if let Some(c) = &p.chart {
        let mp = chart_plot(&u, c);
        let (png, _) = map_plot(&mp, 1100, 800).map_err(plot_err(CHART))?;
        files.push((CHART.to_string(), png));
    }
    Ok(files)
}

/// The b × fpm verdict chart, in µm and N·m for a physical pair.
fn chart_plot(u: &Units, c: &Chart) -> MapPlot {
    let mut mp = MapPlot::new(
        "verdict over b × fpm (AFT over the band, nominal scenario)",
        "b",
        "fpm",
        c.b.clone(),
        c.load.clone(),
        c.labels.clone(),
    );
    mp.marked = Some(MarkedPoint {
        x: c.design.0,
        y: c.design.1,
        text: format!(
            "design (b = {}, fpm = {})",
            u.b(c.design.0),
            u.load(c.design.1)
        ),
    });
    if let Some((bx, ly)) = c.tolerance_box {
        let label = if ly.1 > ly.0 {
            "tolerance box (b ± δb × load scenarios)"
        } else {
            "tolerance band (b ± δb at the design load)"
        };
        // Without load scatter the box is a line: give it half a cell of height.
        let cell = (c.load[c.load.len() - 1] - c.load[0]) / (c.load.len().max(2) - 1) as f64;
        let ly = if ly.1 - ly.0 < 0.25 * cell {
            (ly.0 - 0.25 * cell, ly.1 + 0.25 * cell)
        } else {
            ly
        };
        mp.rects.push(Rect {
            x: bx,
            y: ly,
            label: label.into(),
        });
    }
    if let Some(sc) = u.0 {
        // Backlash in µm, load as pinion torque.
        let (x, y) = (
            |b: f64| sc.backlash_um_of_b(b),
            |f: f64| sc.torque_of_fpm(f),
        );
        mp.x = mp.x.iter().map(|&b| x(b)).collect();
        mp.y = mp.y.iter().map(|&f| y(f)).collect();
        if let Some(m) = &mut mp.marked {
            (m.x, m.y) = (x(m.x), y(m.y));
        }
        for r in &mut mp.rects {
            r.x = (x(r.x.0), x(r.x.1));
            r.y = (y(r.y.0), y(r.y.1));
        }
        mp.x_label = format!("backlash (µm, {})", u.measure().unwrap_or_default());
        mp.y_label = "pinion torque (N·m)".into();
    }
    mp
}
