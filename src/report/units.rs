//! Physical values beside the non-dimensional ones (docs/model.md §11), when the problem is a
//! physical gear pair: backlash in µm, load in N·m, speed in rpm and mesh frequency in Hz.

use crate::config::Problem;
use crate::units::Scales;
use serde::Serialize;

/// The scales of a physical problem, or nothing.
#[derive(Clone, Copy)]
pub struct Units<'a>(pub Option<&'a Scales>);

/// A backlash range in the user's measure.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BacklashUm {
    pub lo_um: f64,
    pub hi_um: f64,
    /// E.g. "normal backlash at the outer cone".
    pub measure: String,
}

impl<'a> Units<'a> {
    pub fn of(problem: &'a Problem) -> Units<'a> {
        Units(problem.physical.as_ref().map(|p| &p.conversion.scales))
    }

    /// The user's backlash measure in words.
    pub fn measure(&self) -> Option<String> {
        self.0.map(|s| {
            format!(
                "{} backlash at the {} cone",
                s.backlash_measure.name(),
                s.backlash_at.name()
            )
        })
    }

    /// b, with the backlash in µm.
    pub fn b(&self, b: f64) -> String {
        match self.0 {
            Some(s) => format!("{b:.4} ({:.1} µm)", s.backlash_um_of_b(b)),
            None => format!("{b:.4}"),
        }
    }

    /// A b range in µm.
    pub fn b_range(&self, lo: f64, hi: f64) -> Option<BacklashUm> {
        let s = self.0?;
        Some(BacklashUm {
            lo_um: s.backlash_um_of_b(lo),
            hi_um: s.backlash_um_of_b(hi),
            measure: self.measure().unwrap_or_default(),
        })
    }

    /// fpm, with the pinion torque in N·m.
    pub fn load(&self, fpm: f64) -> String {
        match self.0 {
            Some(s) => format!("{fpm:.4} ({:.1} N·m)", s.torque_of_fpm(fpm)),
            None => format!("{fpm:.4}"),
        }
    }

    /// Ω, with the pinion speed and the mesh frequency.
    pub fn omega(&self, w: f64) -> String {
        match self.0 {
            Some(s) => format!("{w:.4} ({:.0} rpm, {:.0} Hz)", s.rpm_of(w), s.mesh_hz_of(w)),
            None => format!("{w:.4}"),
        }
    }

    /// A value of a model parameter, with its physical value where there is one.
    pub fn param(&self, p: crate::model::Param, v: f64) -> String {
        use crate::model::Param;
        match p {
            Param::B => self.b(v),
            Param::Fpm => self.load(v),
            _ => format!("{v:.5}"),
        }
    }
}

/// The text printed by `gearopt convert`: the derived quantities with their formulas and
/// inputs, the warnings, the AGMA recommended range.
pub fn conversion_text(problem: &Problem, c: &crate::units::Conversion) -> String {
    use std::fmt::Write as _;
    let s = &c.scales;
    let mut t = format!(
        "gearopt convert: {} — f_n = {:.1} Hz (Ω = 1 at {:.0} rpm pinion speed), b_c = {:.3} µm, \
         k_m·b_c = {:.1} N\n\n{:<12} {:>16} {:<10} formula [inputs]\n",
        problem.name,
        s.natural_frequency_hz(),
        s.rpm_of(1.0),
        s.length_scale_um,
        s.force_scale_n(),
        "quantity",
        "value",
        "unit"
    );
    t.push_str(&c.table());
    for w in &c.warnings {
        let _ = writeln!(t, "warning: {w}");
    }
    for l in &c.load_cases {
        let _ = writeln!(
            t,
            "load case: T1 = {} N·m → fpm = {:.6}",
            l.torque_nm, l.fpm
        );
    }
    if let Some(a) = &c.agma {
        let _ = writeln!(
            t,
            "AGMA recommended backlash (quality {}, diametral pitch {:.2}/in): {:.1}–{:.1} µm \
             normal at the outer cone → b ∈ [{:.4}, {:.4}] ({})",
            a.range.quality_band,
            a.range.diametral_pitch,
            a.range.min_um,
            a.range.max_um,
            a.b_min,
            a.b_max,
            a.range.source
        );
    }
    t
}

/// A physical quantity of a model parameter: column name, axis label, conversion.
type Physical<'s> = (&'static str, String, Box<dyn Fn(f64) -> f64 + 's>);

impl<'a> Units<'a> {
    /// The physical form of a model parameter, where it has one: b in µm (the user's backlash
    /// measure), fpm as pinion torque in N·m, fe in µm.
    pub fn param_physical(&self, param: crate::model::Param) -> Option<Physical<'a>> {
        use crate::model::Param;
        let s = self.0?;
        Some(match param {
            Param::B => (
                "backlash_um",
                format!("backlash (µm, {})", self.measure().unwrap_or_default()),
                Box::new(move |b| s.backlash_um_of_b(b)),
            ),
            Param::Fpm => (
                "torque_nm",
                "pinion torque (N·m)".into(),
                Box::new(move |f| s.torque_of_fpm(f)),
            ),
            Param::Fe => (
                "transmission_error_um",
                "transmission error amplitude (µm)".into(),
                Box::new(move |f| s.um_of(f)),
            ),
            _ => return None,
        })
    }
}

impl Units<'_> {
    /// A frequency-response picture in the designer's axes: pinion speed in rpm and λ in µm,
    /// with the non-dimensional scales in the title (nothing changes for a non-dimensional
    /// problem).
    pub fn sweep_plot(&self, p: &mut crate::plot::SweepPlot) {
        let Some(s) = self.0 else { return };
        let (x, y) = (|w: f64| s.rpm_of(w), |l: f64| s.um_of(l));
        for q in p
            .points
            .iter_mut()
            .chain(p.overlays.iter_mut().flat_map(|o| o.points.iter_mut()))
        {
            (q.omega, q.lambda_amp) = (x(q.omega), y(q.lambda_amp));
            (q.lambda_min, q.lambda_max) = (y(q.lambda_min), y(q.lambda_max));
        }
        for f in &mut p.folds {
            (f.omega, f.lambda_amp) = (x(f.omega), y(f.lambda_amp));
        }
        for i in &mut p.impacts {
            (i.omega_lo, i.omega_hi) = (x(i.omega_lo), x(i.omega_hi));
        }
        p.band = p.band.map(|(a, b)| (x(a), x(b)));
        p.backlash = p.backlash.map(y);
        p.x_label = "pinion speed (rpm)".into();
        // Not the backlash's measure (normal, at the outer cone as a rule): say which.
        p.y_label = "dynamic transmission error λ (µm on the line of action, mean cone)".into();
        p.title = format!(
            "{} — Ω = n₁ / {:.0} rpm, λ in units of b_c = {:.2} µm",
            p.title,
            s.rpm_of(1.0),
            s.length_scale_um
        );
    }

    /// A map picture in the designer's axes: pinion speed in rpm on x, and the parameter on y
    /// in µm (b, fe) or N·m (fpm) where it has a physical unit.
    pub fn map_plot(&self, p: &mut crate::plot::MapPlot, param: crate::model::Param) {
        let Some(s) = self.0 else { return };
        let x = |w: f64| s.rpm_of(w);
        let (y, label): (Box<dyn Fn(f64) -> f64 + '_>, String) = match self.param_physical(param) {
            Some((_, label, f)) => (f, label),
            None => (Box::new(|v| v), p.y_label.clone()),
        };
        p.x = p.x.iter().map(|&w| x(w)).collect();
        p.y = p.y.iter().map(|&v| y(v)).collect();
        p.band = p.band.map(|(a, b)| (x(a), x(b)));
        if let Some(m) = &mut p.marked {
            (m.x, m.y) = (x(m.x), y(m.y));
        }
        for r in &mut p.rects {
            r.x = (x(r.x.0), x(r.x.1));
            r.y = (y(r.y.0), y(r.y.1));
        }
        for b in &mut p.boundary {
            *b = (x(b.0), y(b.1));
        }
        p.x_label = "pinion speed (rpm)".into();
        p.y_label = label;
        p.title = format!("{} — Ω = n₁ / {:.0} rpm", p.title, s.rpm_of(1.0));
    }
}

/// The AGMA rule of thumb beside the dynamically safe ranges (docs/model.md §11).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AgmaComparison {
    pub recommended: crate::units::AgmaRange,
    /// The recommended range in model b.
    pub b_range: (f64, f64),
    /// Where it overlaps the safe intervals and the robust intervals.
    pub overlap_safe: Vec<crate::units::Overlap>,
    pub overlap_robust: Vec<crate::units::Overlap>,
    pub note: String,
}

/// The comparison for a physical pair with a quality class, given the safe and robust
/// intervals (model b).
pub fn agma_comparison(
    problem: &Problem,
    safe: &[(f64, f64)],
    robust: &[(f64, f64)],
) -> Option<AgmaComparison> {
    let a = problem.physical.as_ref()?.conversion.agma.as_ref()?;
    let overlap_safe = a.overlap(safe);
    let overlap_robust = a.overlap(robust);
    let list = |v: &[crate::units::Overlap]| {
        v.iter()
            .map(|o| format!("{:.1}–{:.1} µm", o.um_lo, o.um_hi))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let note = format!(
        "AGMA recommended backlash for quality class {} at diametral pitch {:.2}/in: \
         {:.1}–{:.1} µm (normal backlash at the outer cone, a rule of thumb for lubrication and \
         thermal allowance, independent of the dynamics; {}). {}",
        a.range.quality_band,
        a.range.diametral_pitch,
        a.range.min_um,
        a.range.max_um,
        a.range.source,
        match (overlap_robust.is_empty(), overlap_safe.is_empty()) {
            (false, _) => format!(
                "It overlaps the robust safe range at {}.",
                list(&overlap_robust)
            ),
            (true, false) => format!(
                "It overlaps the safe range at {} but not the robust range.",
                list(&overlap_safe)
            ),
            (true, true) => "It does not overlap the dynamically safe range.".into(),
        }
    );
    Some(AgmaComparison {
        recommended: a.range.clone(),
        b_range: (a.b_min, a.b_max),
        overlap_safe,
        overlap_robust,
        note,
    })
}
