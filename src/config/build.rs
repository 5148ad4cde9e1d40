//! From the file's sections to the library's types, one function per section; the range
//! checks are the library types' own `validate` (one rule per value), called here in one pass.

use super::file::{
    DesignSection, MapSection, MethodKey, ModelSection, OperatingSection, ProblemFile,
    SimulateSection, SweepSection,
};
use super::{Physical, Problem, ProblemError};
use crate::check::{check_range, RangeError};
use crate::continuation::Settings as ContinuationSettings;
use crate::design::{Band, Constraints, DesignConfig, Spread, Tolerances, Variable, Weights};
use crate::grid::parse_grid;
use crate::hbm::Form;
use crate::map::{ExtraStarts, MapConfig};
use crate::model::{Harmonic, Model, Param};
use crate::response::SweepConfig;
use crate::timedomain::{SteadySettings, Tolerances as IntegratorTolerances};
use crate::units::GearPair;

/// Build and validate every section of a parsed file.
pub(super) fn problem(file: ProblemFile, name: &str) -> Result<Problem, ProblemError> {
    let (model, physical) = match (file.model, file.gear) {
        (Some(_), Some(_)) => {
            return Err(RangeError {
                key: "gear".into(),
                value: f64::NAN,
                allowed: "exactly one of [model] (non-dimensional) and [gear] (physical)".into(),
                reason: "both [model] and [gear] are given".into(),
            }
            .into())
        }
        (None, Some(table)) => {
            let conversion = GearPair::from_table(&table)?.convert()?;
            (conversion.model.clone(), Some(Physical { conversion }))
        }
        (m, None) => (model(m.unwrap_or_default())?, None),
    };
    let sweep = sweep(&file.sweep, &file.continuation, file.solver, file.stability)?;
    let map = map(&file.map, &model, &sweep)?;
    let simulate = simulate(&file.simulate)?;
    let operating = file
        .operating
        .map(|o| operating(&o, physical.as_ref()))
        .transpose()?;
    let design = match file.design {
        None => None,
        Some(d) => {
            if operating.is_none() {
                return Err(RangeError {
                    key: "operating".into(),
                    value: f64::NAN,
                    allowed: "an [operating] section with omega_lo and omega_hi".into(),
                    reason: "[design] needs the operating band".into(),
                }
                .into());
            }
            Some(design(&d, &model, simulate, physical.as_ref())?)
        }
    };
    Ok(Problem {
        name: name.to_string(),
        model,
        physical,
        sweep,
        map,
        operating,
        design,
        simulate,
        origin: Default::default(),
    })
}

/// A fixed-length list `[x, y, z]`.
fn triple(key: &str, v: &[f64]) -> Result<[f64; 3], RangeError> {
    <[f64; 3]>::try_from(v).map_err(|_| RangeError::length(key, v.len(), "3 values [x, y, z]"))
}

/// Harmonics l = 2, 3, … with their phases (one phase per amplitude; default 0).
fn harmonics(
    amp_key: &str,
    amps: &[f64],
    phase_key: &str,
    phases: Option<&Vec<f64>>,
) -> Result<Vec<Harmonic>, RangeError> {
    // Their number is checked once, by Model::validate (MAX_EXTRA_HARMONICS).
    let zeros = vec![0.0; amps.len()];
    let phases = phases.unwrap_or(&zeros);
    if phases.len() != amps.len() {
        return Err(RangeError::length(
            phase_key,
            phases.len(),
            &format!("one phase per entry of {amp_key} ({} entries)", amps.len()),
        ));
    }
    Ok(amps
        .iter()
        .zip(phases)
        .map(|(&amplitude, &phase_deg)| Harmonic {
            amplitude,
            phase_deg,
        })
        .collect())
}

fn model(m: ModelSection) -> Result<Model, RangeError> {
    let mut model = Model {
        b: m.b,
        alpha: m.alpha,
        fe: m.fe,
        fpm: m.fpm,
        fpv: m.fpv,
        xi_h: m.xi_h,
        mu1: m.mu1,
        mu2: m.mu2,
        stiffness_phase_deg: m.stiffness_phase_deg,
        error_phase_deg: m.error_phase_deg,
        pressure_angle_deg: m.pressure_angle_deg,
        pitch_cone_angle_deg: m.pitch_cone_angle_deg,
        stiffness_harmonics: harmonics(
            "model.stiffness_harmonics",
            &m.stiffness_harmonics,
            "model.stiffness_harmonic_phases_deg",
            m.stiffness_harmonic_phases_deg.as_ref(),
        )?,
        error_harmonics: harmonics(
            "model.error_harmonics",
            &m.error_harmonics,
            "model.error_harmonic_phases_deg",
            m.error_harmonic_phases_deg.as_ref(),
        )?,
        ..Model::default()
    };
    if let Some(k) = m.support_k {
        model.support_k = [[k; 3]; 2];
    }
    if let Some(x) = m.support_xi {
        model.support_xi = [[x; 3]; 2];
    }
    for (key, v, (slot, j)) in [
        ("model.support_k_pinion", &m.support_k_pinion, (0, 0)),
        ("model.support_k_gear", &m.support_k_gear, (0, 1)),
        ("model.support_xi_pinion", &m.support_xi_pinion, (1, 0)),
        ("model.support_xi_gear", &m.support_xi_gear, (1, 1)),
    ] {
        if let Some(v) = v {
            let t = triple(key, v)?;
            if slot == 0 {
                model.support_k[j] = t;
            } else {
                model.support_xi[j] = t;
            }
        }
    }
    model.validate()?;
    Ok(model)
}

/// The harmonic-balance form of `method`, `harmonics`, `samples` in `section`.
fn form(
    section: &str,
    method: MethodKey,
    harmonics: Option<usize>,
    samples: Option<usize>,
    default_h: usize,
) -> Result<Form, RangeError> {
    let form = match method {
        MethodKey::Df => {
            if let Some(h) = harmonics.filter(|&h| h != 1) {
                return Err(RangeError::new(
                    format!("{section}.harmonics"),
                    h as f64,
                    "1 with method = \"df\" (use method = \"aft\" for more)",
                ));
            }
            if let Some(n) = samples {
                return Err(RangeError::new(
                    format!("{section}.samples"),
                    n as f64,
                    "only with method = \"aft\" (the first-order form has closed-form harmonics)",
                ));
            }
            Form::Df
        }
        MethodKey::Aft => {
            let h = harmonics.unwrap_or(default_h);
            Form::Aft {
                harmonics: h,
                samples: samples.unwrap_or_else(|| Form::default_samples(h.min(64))),
            }
        }
    };
    form.validate(section)?;
    Ok(form)
}

fn sweep(
    s: &SweepSection,
    c: &super::file::ContinuationSection,
    solver: crate::solver::SolverSettings,
    stability: crate::stability::StabilitySettings,
) -> Result<SweepConfig, RangeError> {
    let cfg = SweepConfig {
        omega_min: s.omega_min,
        omega_max: s.omega_max,
        form: form("sweep", s.method, s.harmonics, s.samples, 9)?,
        continuation: ContinuationSettings {
            ds: c.ds,
            ds_min: c.ds_min,
            ds_max: c.ds_max,
            max_dparam: c.max_domega,
            max_angle_deg: c.max_angle_deg,
            max_steps: c.max_steps,
            ..ContinuationSettings::default()
        },
        solver,
        stability,
        parallel: true,
        window: None,
    };
    cfg.validate()?;
    Ok(cfg)
}

/// A `[lo, hi]` pair.
fn pair(key: &str, v: &[f64]) -> Result<(f64, f64), RangeError> {
    match v {
        [a, b] => Ok((*a, *b)),
        _ => Err(RangeError::length(key, v.len(), "2 values [lo, hi]")),
    }
}

/// The `[map]` plane: every key is checked, whatever the command; the plane exists when its
/// parameter and range are given.
fn map(
    m: &MapSection,
    model: &Model,
    sweep: &SweepConfig,
) -> Result<Option<MapConfig>, RangeError> {
    let (nx, ny) = parse_grid(&m.grid).ok_or_else(|| RangeError {
        key: "map.grid".into(),
        value: f64::NAN,
        allowed: "\"NXxNY\" with positive integers, e.g. \"801x501\"".into(),
        reason: format!("cannot read `{}`", m.grid),
    })?;
    let x_range = match &m.x_range {
        Some(v) => pair("map.x_range", v)?,
        None => (sweep.omega_min, sweep.omega_max),
    };
    let y_range = m
        .y_range
        .as_ref()
        .map(|v| pair("map.y_range", v))
        .transpose()?;
    let cfg = |param: Param, y_range: (f64, f64)| MapConfig {
        param,
        y_range,
        x_range,
        nx,
        ny,
        extra: ExtraStarts {
            per_row: m.extra_starts,
            amplitude_factors: m.extra_amplitude_factors.clone(),
        },
        max_domega: m.max_domega,
        ds_max: m.ds_max,
        max_angle_deg: m.max_angle_deg,
        sweep: sweep.clone(),
        trace_range: None,
        shift_rows: m.shift_rows,
    };
    match (m.param, y_range) {
        (Some(param), Some(y)) => {
            let c = cfg(param, y);
            c.validate(model)?;
            Ok(Some(c))
        }
        (Some(_), None) => Err(RangeError {
            key: "map.y_range".into(),
            value: f64::NAN,
            allowed: "[lo, hi] with lo < hi (or --y-range LO,HI)".into(),
            reason: "missing".into(),
        }),
        (None, Some(_)) => Err(RangeError {
            key: "map.param".into(),
            value: f64::NAN,
            allowed: format!("one of {} (or --y PARAM)", Param::all_names()),
            reason: "missing".into(),
        }),
        (None, None) => {
            // No plane: the settings are still checked (on a placeholder plane in b).
            cfg(Param::B, (model.b, model.b * 2.0)).validate_settings()?;
            Ok(None)
        }
    }
}

fn simulate(s: &SimulateSection) -> Result<SteadySettings, RangeError> {
    let d = SteadySettings::default();
    let settings = SteadySettings {
        tolerances: IntegratorTolerances {
            rtol: s.rtol,
            atol: s.atol,
            ..d.tolerances
        },
        strobe_tol: s.strobe_tol,
        max_periods: s.max_periods,
        ..d
    };
    settings.validate().map_err(|e| match e {
        crate::timedomain::SimulateError::Setting {
            name,
            value,
            allowed,
        } => RangeError::new(name, value, allowed),
        other => RangeError {
            key: "simulate".into(),
            value: f64::NAN,
            allowed: "valid time-integration settings".into(),
            reason: other.to_string(),
        },
    })?;
    Ok(settings)
}

/// The band, in Ω or (for a physical pair) in pinion rpm.
fn operating(o: &OperatingSection, physical: Option<&Physical>) -> Result<Band, RangeError> {
    let missing = |k: &str, allowed: &str| RangeError {
        key: format!("operating.{k}"),
        value: f64::NAN,
        allowed: allowed.into(),
        reason: "missing".into(),
    };
    let band = match (o.omega_lo, o.omega_hi, o.rpm_lo, o.rpm_hi, physical) {
        (Some(lo), Some(hi), None, None, _) => Band {
            omega_lo: lo,
            omega_hi: hi,
        },
        (None, None, Some(lo), Some(hi), Some(p)) => {
            check_range("operating.rpm_lo", lo, |v| v > 0.0, "rpm_lo > 0")?;
            check_range("operating.rpm_hi", hi, |v| v > lo, "rpm_hi > rpm_lo")?;
            let s = &p.conversion.scales;
            Band {
                omega_lo: s.omega_of_rpm(lo),
                omega_hi: s.omega_of_rpm(hi),
            }
        }
        (_, _, rlo, rhi, None) if rlo.is_some() || rhi.is_some() => {
            return Err(RangeError {
                key: if rlo.is_some() {
                    "operating.rpm_lo"
                } else {
                    "operating.rpm_hi"
                }
                .into(),
                value: f64::NAN,
                allowed: "omega_lo, omega_hi (rpm_lo, rpm_hi need a physical [gear] section)"
                    .into(),
                reason: "no [gear] section to convert speeds".into(),
            })
        }
        (lo, hi, None, None, _) => {
            // A value given beside the missing one is checked first: it may be the mistake.
            for (k, v) in [("operating.omega_lo", lo), ("operating.omega_hi", hi)] {
                if let Some(v) = v {
                    check_range(k, v, |v| v > 0.0, "0 < omega_lo < omega_hi")?;
                }
            }
            let allowed = "0 < omega_lo < omega_hi (or rpm_lo, rpm_hi with [gear])";
            return Err(match lo {
                None => missing("omega_lo", allowed),
                Some(_) => missing(if hi.is_none() { "omega_hi" } else { "omega_lo" }, allowed),
            });
        }
        _ => {
            return Err(RangeError {
                key: "operating".into(),
                value: f64::NAN,
                allowed: "either omega_lo, omega_hi or rpm_lo, rpm_hi (both of one pair)".into(),
                reason: "the band is given incompletely or twice".into(),
            })
        }
    };
    band.validate()?;
    Ok(band)
}

/// A design variable's name and bounds in model terms: a model parameter, or (for a physical
/// pair) `backlash_um` / `torque_nm` converted to b / fpm.
fn variable(
    name: &str,
    bounds: &[f64],
    physical: Option<&Physical>,
) -> Result<Variable, RangeError> {
    let key = format!("design.variables.{name}");
    let (lo, hi) = pair(&key, bounds)?;
    let (param, lower, upper) = match (name, physical) {
        ("backlash_um", Some(p)) => {
            let s = &p.conversion.scales;
            (Param::B, s.b_of_backlash_um(lo), s.b_of_backlash_um(hi))
        }
        ("torque_nm", Some(p)) => {
            let s = &p.conversion.scales;
            (Param::Fpm, s.fpm_of_torque(lo), s.fpm_of_torque(hi))
        }
        _ => {
            let param = Param::parse(name).ok_or_else(|| RangeError {
                key: key.clone(),
                value: f64::NAN,
                allowed: format!(
                    "one of {}{}",
                    Param::all_names(),
                    if physical.is_some() {
                        ", backlash_um, torque_nm"
                    } else {
                        ""
                    }
                ),
                reason: format!("unknown parameter `{name}`"),
            })?;
            (param, lo, hi)
        }
    };
    if let (Param::B, Some(f)) = (param, physical.and_then(Physical::backlash_floor)) {
        f.check(&key, lo, lower, name == "backlash_um")?;
    }
    Ok(Variable {
        param,
        lower,
        upper,
    })
}

/// `[design.tolerances]`: `<param> = δ` (±) or `[lo, hi]`, `load_cases = [fpm, …]`; for a
/// physical pair also `backlash_um = δ`, `torque_nm = δ | [lo, hi]`,
/// `transmission_error_um = δ | [lo, hi]`, and the `[gear]` load cases.
fn tolerances(d: &DesignSection, physical: Option<&Physical>) -> Result<Tolerances, RangeError> {
    let mut t = Tolerances::default();
    for (name, value) in &d.tolerances {
        let key = format!("design.tolerances.{name}");
        let spread = match value {
            toml::Value::Float(_) | toml::Value::Integer(_) => {
                Spread::PlusMinus(number(&key, value)?)
            }
            toml::Value::Array(a) => {
                let v: Vec<f64> = a
                    .iter()
                    .map(|x| number(&key, x))
                    .collect::<Result<_, _>>()?;
                if name == "load_cases" || name == "load_cases_nm" {
                    Spread::Cases(v)
                } else {
                    let (lo, hi) = pair(&key, &v)?;
                    Spread::Range(lo, hi)
                }
            }
            _ => {
                return Err(RangeError {
                    key,
                    value: f64::NAN,
                    allowed: "a number (± tolerance) or [lo, hi]".into(),
                    reason: format!("`{value}`"),
                })
            }
        };
        let (param, spread) = physical_tolerance(name, spread, physical, &key)?;
        if param == Param::B {
            match spread {
                Spread::PlusMinus(db) => t.b = db,
                _ => {
                    return Err(RangeError {
                        key,
                        value: f64::NAN,
                        allowed: "± a number: the backlash tolerance".into(),
                        reason: "a range or cases for b".into(),
                    })
                }
            }
        } else {
            t.scatter.push((param, spread));
        }
    }
    if let Some(p) = physical {
        let cases: Vec<f64> = p
            .conversion
            .load_cases
            .iter()
            .skip(1)
            .map(|c| c.fpm)
            .collect();
        if !cases.is_empty() && !t.scatter.iter().any(|(q, _)| *q == Param::Fpm) {
            // Named here: the cases would otherwise be refused under a key the file lacks.
            if let Some(v) = d
                .variables
                .keys()
                .find(|k| *k == "torque_nm" || Param::parse(k) == Some(Param::Fpm))
            {
                return Err(RangeError {
                    key: "gear.load_cases_nm".into(),
                    value: f64::NAN,
                    allowed: "no load cases when the load is a design variable (its scatter is \
                              design.tolerances.torque_nm = ±δ)"
                        .into(),
                    reason: format!("the load is chosen by the design (design.variables.{v})"),
                });
            }
            t.scatter.push((Param::Fpm, Spread::Cases(cases)));
        }
        // Both conversions are proportional (docs/model.md §11.5, §11.7).
        let s = &p.conversion.scales;
        t.physical = vec![
            (Param::Fpm, s.torque_of_fpm(1.0), "N·m"),
            (Param::Fe, s.um_of(1.0), "µm"),
        ];
    }
    Ok(t)
}

/// A TOML number.
fn number(key: &str, v: &toml::Value) -> Result<f64, RangeError> {
    match v {
        toml::Value::Float(x) => Ok(*x),
        toml::Value::Integer(i) => Ok(*i as f64),
        other => Err(RangeError {
            key: key.into(),
            value: f64::NAN,
            allowed: "a number".into(),
            reason: format!("`{other}`"),
        }),
    }
}

/// The parameter and spread of a tolerance key, physical names converted to model terms.
fn physical_tolerance(
    name: &str,
    spread: Spread,
    physical: Option<&Physical>,
    key: &str,
) -> Result<(Param, Spread), RangeError> {
    // These scales are linear through 0, so a ± amount converts like a value.
    let scale = |f: &dyn Fn(f64) -> f64, s: Spread| match s {
        Spread::PlusMinus(d) => Spread::PlusMinus(f(d)),
        Spread::Range(lo, hi) => Spread::Range(f(lo), f(hi)),
        Spread::Cases(v) => Spread::Cases(v.into_iter().map(f).collect()),
    };
    match (name, physical) {
        ("backlash_um", Some(p)) => {
            let s = p.conversion.scales.clone();
            Ok((Param::B, scale(&|u| s.b_of_backlash_um(u), spread)))
        }
        ("torque_nm" | "load_cases_nm", Some(p)) => {
            let s = p.conversion.scales.clone();
            Ok((Param::Fpm, scale(&|t| s.fpm_of_torque(t), spread)))
        }
        ("transmission_error_um", Some(p)) => {
            let s = p.conversion.scales.clone();
            Ok((Param::Fe, scale(&|u| s.lambda_of_um(u), spread)))
        }
        ("load_cases", _) => Ok((Param::Fpm, spread)),
        _ => {
            let param = Param::parse(name).ok_or_else(|| RangeError {
                key: key.into(),
                value: f64::NAN,
                allowed: format!(
                    "one of {}, load_cases{}",
                    Param::all_names(),
                    if physical.is_some() {
                        ", backlash_um, torque_nm, load_cases_nm, transmission_error_um"
                    } else {
                        ""
                    }
                ),
                reason: format!("unknown parameter `{name}`"),
            })?;
            Ok((param, spread))
        }
    }
}

fn design(
    d: &DesignSection,
    model: &Model,
    time: SteadySettings,
    physical: Option<&Physical>,
) -> Result<DesignConfig, RangeError> {
    let variables = d
        .variables
        .iter()
        .map(|(name, bounds)| variable(name, bounds, physical))
        .collect::<Result<Vec<_>, _>>()?;
    let band_safe = match d.band_state.as_str() {
        "1/0" => true,
        "any" => false,
        other => {
            return Err(RangeError {
                key: "design.band_state".into(),
                value: f64::NAN,
                allowed: "\"1/0\" (hard constraint) or \"any\"".into(),
                reason: format!("`{other}`"),
            })
        }
    };
    let grid = |key: &str, s: &str| {
        parse_grid(s).ok_or_else(|| RangeError {
            key: key.into(),
            value: f64::NAN,
            allowed: "\"NXxNY\" with positive integers, e.g. \"161x49\"".into(),
            reason: format!("cannot read `{s}`"),
        })
    };
    let cfg = DesignConfig {
        variables,
        weights: Weights {
            peak_amp: d.weights.peak_amp,
            jump_width: d.weights.jump_width,
            impact_width: d.weights.impact_width,
        },
        constraints: Constraints {
            band_safe,
            peak_amp_max: d.peak_amp_max,
            contact_margin_min: d.contact_margin_min,
            fold_margin_min: d.fold_margin_min,
        },
        form: form("design", d.method, d.harmonics, d.samples, 5)?,
        seed: d.seed,
        particles: d.particles,
        iterations: d.iterations,
        sqp_iterations: d.sqp_iterations,
        radius: d.radius,
        verify_harmonics: d.verify_harmonics,
        verify_points: d.verify_points,
        candidates: d.candidates,
        safe_grid: d.safe_grid,
        safe_tol: d.safe_tol,
        map_grid: grid("design.map_grid", &d.map_grid)?,
        chart_grid: grid("design.chart_grid", &d.chart_grid)?,
        tolerances: tolerances(d, physical)?,
        time,
        backlash_floor: physical.and_then(Physical::backlash_floor),
    };
    cfg.validate(model)?;
    Ok(cfg)
}
