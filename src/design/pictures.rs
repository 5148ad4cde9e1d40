//! The data of a design report's pictures (docs/model.md §12), all computed with the deciding
//! form: the design's frequency response (the search form's as an overlay), the Ω × b map at
//! the design load, and a b × load chart of the verdict with the tolerance box.

use super::decide::Decision;
use super::{Band, DesignConfig, Judge, Spread};
use crate::grid::linspace;
use crate::map::{domain_map, DomainMap, ExtraStarts, MapConfig};
use crate::model::{Model, Param};
use crate::response::{sweep, FrequencyResponse, SweepConfig};
use rayon::prelude::*;
use serde::Serialize;

/// The verdict over a b × load grid.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Chart {
    pub b: Vec<f64>,
    pub load: Vec<f64>,
    /// Row-major by load: `safe`, the worst band state when the band is not `1/0`, or
    /// `1/0, margin` when only a margin constraint is violated (`?`: the sweep failed).
    pub labels: Vec<String>,
    /// The design and the tolerance box (b ± δb × the load's scenario range).
    pub design: (f64, f64),
    pub tolerance_box: Option<((f64, f64), (f64, f64))>,
}

/// The pictures' data; any part whose computation failed is `None` with a note.
#[derive(Clone, Debug, Serialize)]
pub struct Pictures {
    /// The design pictured.
    #[serde(skip)]
    pub model: Model,
    #[serde(skip)]
    pub response: Option<FrequencyResponse>,
    #[serde(skip)]
    pub proposal_response: Option<FrequencyResponse>,
    #[serde(skip)]
    pub map: Option<DomainMap>,
    #[serde(skip)]
    pub map_config: Option<MapConfig>,
    pub chart: Option<Chart>,
    pub b_range: (f64, f64),
    pub sweeps: usize,
    pub notes: Vec<String>,
}

/// The pictures of the design `model` (b and the variables set).
pub fn pictures(
    model: &Model,
    sweep_cfg: &SweepConfig,
    band: &Band,
    d: &DesignConfig,
    decision: Option<&Decision>,
) -> Pictures {
    let form = d.deciding_form();
    let mut notes = Vec::new();
    let full = SweepConfig {
        form,
        window: None,
        ..sweep_cfg.clone()
    };
    let b_range = d.b_scan(model.b);
    // The plane around the band (three band widths either side); each row is still traced
    // from the sweep's start.
    let w = band.width();
    let map_config = MapConfig {
        param: Param::B,
        y_range: b_range,
        x_range: (
            (band.omega_lo - 3.0 * w).max(sweep_cfg.omega_min),
            (band.omega_hi + 3.0 * w).min(sweep_cfg.omega_max),
        ),
        trace_range: Some((sweep_cfg.omega_min, sweep_cfg.omega_max)),
        nx: d.map_grid.0,
        ny: d.map_grid.1,
        extra: ExtraStarts::default(),
        max_domega: MapConfig::MAX_DOMEGA,
        ds_max: MapConfig::DS_MAX,
        max_angle_deg: MapConfig::MAX_ANGLE_DEG,
        sweep: full.clone(),
        shift_rows: true,
    };
    let ((response, proposal_response), (map, chart)) = rayon::join(
        || {
            rayon::join(
                || sweep(model, &full),
                || {
                    (d.form != form).then(|| {
                        sweep(
                            model,
                            &SweepConfig {
                                form: d.form,
                                ..full.clone()
                            },
                        )
                    })
                },
            )
        },
        || {
            rayon::join(
                || domain_map(model, &map_config, &|| {}),
                || chart(model, sweep_cfg, band, d, b_range, decision),
            )
        },
    );
    let response = noted(&mut notes, "response", response);
    let proposal_response =
        proposal_response.and_then(|r| noted(&mut notes, "search-form response", r));
    let map = noted(&mut notes, "map", map);
    Pictures {
        model: model.clone(),
        sweeps: 2 + d.map_grid.1 + chart.1,
        response,
        proposal_response,
        map,
        map_config: Some(map_config),
        chart: Some(chart.0),
        b_range,
        notes,
    }
}

/// The b × load chart; returns it with the number of sweeps.
fn chart(
    model: &Model,
    sweep_cfg: &SweepConfig,
    band: &Band,
    d: &DesignConfig,
    b_range: (f64, f64),
    decision: Option<&Decision>,
) -> (Chart, usize) {
    let judge = Judge::new(sweep_cfg, *band, d);
    let form = d.deciding_form();
    let db = d.tolerances.b;
    let load_scatter = d
        .tolerances
        .scatter
        .iter()
        .find(|(p, _)| *p == Param::Fpm)
        .map(|(_, s): &(Param, Spread)| {
            let e = s.extremes(model.fpm);
            (
                e.iter().copied().fold(model.fpm, f64::min),
                e.iter().copied().fold(model.fpm, f64::max),
            )
        })
        .unwrap_or((model.fpm, model.fpm));
    // Around the design load (±50 %) and over every load scenario with a tenth of a margin
    // (the tolerance box must fit), inside the load's bounds when it is a variable.
    let around = (
        (0.5 * model.fpm).min(0.9 * load_scatter.0),
        (1.5 * model.fpm).max(1.1 * load_scatter.1),
    );
    let load_range = d
        .variables
        .iter()
        .find(|v| v.param == Param::Fpm)
        .map(|v| (around.0.max(v.lower), around.1.min(v.upper)))
        .unwrap_or(around);
    let bs = linspace(b_range, d.chart_grid.0);
    let loads = linspace(load_range, d.chart_grid.1);
    let cells: Vec<(f64, f64)> = loads
        .iter()
        .flat_map(|&l| bs.iter().map(move |&b| (b, l)))
        .collect();
    let labels = cells
        .par_iter()
        .map(|&(b, l)| {
            let m = model.with(Param::B, b).with(Param::Fpm, l);
            match judge.judge(&m, form) {
                Ok(j) if j.verdict.safe => "safe".to_string(),
                Ok(j) if !j.metrics.band_safe => j
                    .metrics
                    .band_states
                    .iter()
                    .filter(|(_, _, s)| s != "1/0")
                    .max_by(|a, c| (a.1 - a.0).total_cmp(&(c.1 - c.0)))
                    .map(|s| s.2.clone())
                    .unwrap_or_else(|| "?".into()),
                Ok(_) => "1/0, margin".to_string(),
                Err(_) => "?".to_string(),
            }
        })
        .collect();
    let b = decision
        .and_then(|dec| dec.recommendation.as_ref())
        .map(|r| r.b)
        .unwrap_or(model.b);
    let tolerance_box =
        (db > 0.0 || load_scatter.0 < load_scatter.1).then_some(((b - db, b + db), load_scatter));
    (
        Chart {
            b: bs,
            load: loads,
            labels,
            design: (b, model.fpm),
            tolerance_box,
        },
        cells.len(),
    )
}

/// The value, or `None` with a note of why.
fn noted<T, E: std::fmt::Display>(
    notes: &mut Vec<String>,
    what: &str,
    r: Result<T, E>,
) -> Option<T> {
    match r {
        Ok(v) => Some(v),
        Err(e) => {
            notes.push(format!("{what}: {e}"));
            None
        }
    }
}
