//! The search's evaluation of a design vector x: every scenario of the tolerance box judged
//! with the search form; the objective of the nominal response, the verdict of the worst.

use crate::design::safety::{judge, FEASIBILITY_TOL};
use crate::design::scenarios::scenarios;
use crate::design::{Band, DesignConfig, Judge, Metrics};
use crate::model::Model;
use crate::response::SweepConfig;
use serde::Serialize;
use std::collections::HashMap;
use std::sync::Mutex;

/// One evaluated design.
#[derive(Clone, Debug, Serialize)]
pub struct Evaluation {
    /// Values of the design variables, in `DesignConfig::variables` order.
    pub x: Vec<f64>,
    /// Metrics of the nominal response (`None` where a sweep failed: infeasible).
    pub metrics: Option<Metrics>,
    /// The worst over the scenarios, metric by metric.
    pub worst: Option<Metrics>,
    /// Objective of the nominal response.
    pub objective: f64,
    /// Total violation of the worst case.
    pub violation: f64,
    pub error: Option<String>,
}

impl Evaluation {
    /// Feasible for the search.
    pub fn feasible(&self) -> bool {
        self.violation <= FEASIBILITY_TOL && self.metrics.is_some()
    }
}

/// One iteration of the search, for the report's history.
#[derive(Clone, Debug, Serialize)]
pub struct HistoryEntry {
    /// `global` (particle swarm) or `local k` (trust-region SQP from candidate k).
    pub stage: String,
    pub iteration: usize,
    pub x: Vec<f64>,
    /// Objective and total violation (`null` where the design's sweep failed).
    pub objective: Option<f64>,
    pub violation: Option<f64>,
    /// Trust-region radius and acceptance (local stage).
    pub radius: Option<f64>,
    pub accepted: Option<bool>,
}

/// The search's evaluation engine, with a cache of evaluated designs.
pub struct Evaluator<'a> {
    pub model: &'a Model,
    pub judge: Judge,
    pub design: &'a DesignConfig,
    cache: Mutex<HashMap<Vec<u64>, Evaluation>>,
    sweeps: Mutex<usize>,
}

impl<'a> Evaluator<'a> {
    pub fn new(
        model: &'a Model,
        sweep: &SweepConfig,
        band: Band,
        design: &'a DesignConfig,
    ) -> Self {
        Evaluator {
            model,
            judge: Judge::new(sweep, band, design),
            design,
            cache: Mutex::new(HashMap::new()),
            sweeps: Mutex::new(0),
        }
    }

    /// The model at design x.
    pub fn model_at(&self, x: &[f64]) -> Model {
        self.design.model_at(self.model, x)
    }

    /// Evaluate (or recall) design x.
    pub fn eval(&self, x: &[f64]) -> Evaluation {
        let key: Vec<u64> = x.iter().map(|v| v.to_bits()).collect();
        if let Some(e) = self.cache.lock().ok().and_then(|c| c.get(&key).cloned()) {
            return e;
        }
        let nominal = self.model_at(x);
        let all = scenarios(&self.design.tolerances, &nominal);
        let mut judged = Vec::with_capacity(all.len());
        let mut error = None;
        for s in &all {
            match self.judge.judge(&s.apply(&nominal), self.design.form) {
                Ok(j) => judged.push(j.metrics),
                Err(e) => {
                    error = Some(format!("{}: {e}", s.name));
                    break;
                }
            }
        }
        let ran = judged.len() + error.is_some() as usize;
        let e = match (error, Metrics::worst(&judged)) {
            (None, Some(worst)) => {
                let nominal = self.judge.of(judged[0].clone());
                let verdict = judge(&worst, &self.judge.constraints, &self.judge.band);
                Evaluation {
                    x: x.to_vec(),
                    objective: nominal.objective,
                    violation: verdict.total(),
                    metrics: Some(nominal.metrics),
                    worst: Some(worst),
                    error: None,
                }
            }
            (error, _) => Evaluation {
                x: x.to_vec(),
                metrics: None,
                worst: None,
                objective: f64::INFINITY,
                violation: f64::INFINITY,
                error,
            },
        };
        // Counted by the evaluation that enters the cache first: two threads may evaluate the
        // same design at once (particles clamped to the same corner of the box), and the count
        // must not depend on their timing. (Blocking the second thread until the first is done
        // could deadlock: a thread waiting inside a sweep's parallel work may pick up the other
        // particle's evaluation of the same design.) Every caller gets the evaluation in the
        // cache (the same values either way).
        if let Ok(mut c) = self.cache.lock() {
            match c.entry(key) {
                std::collections::hash_map::Entry::Vacant(v) => {
                    v.insert(e.clone());
                    if let Ok(mut n) = self.sweeps.lock() {
                        *n += ran;
                    }
                }
                std::collections::hash_map::Entry::Occupied(o) => return o.get().clone(),
            }
        }
        e
    }

    /// Number of sweeps of the distinct designs the search evaluated (an evaluation repeated
    /// at the same time by another thread, with the same result, is not counted again).
    pub fn sweeps(&self) -> usize {
        self.sweeps.lock().map(|n| *n).unwrap_or(0)
    }

    /// All evaluated designs: feasible ones first, then by violation, objective and x.
    pub fn ranked(&self) -> Vec<Evaluation> {
        let mut v: Vec<Evaluation> = self
            .cache
            .lock()
            .map(|c| c.values().cloned().collect())
            .unwrap_or_default();
        let key = |e: &Evaluation| {
            let viol = if e.violation <= FEASIBILITY_TOL {
                0.0
            } else {
                e.violation
            };
            (viol, e.objective)
        };
        v.sort_by(|a, b| {
            key(a)
                .partial_cmp(&key(b))
                .unwrap_or(std::cmp::Ordering::Equal)
                .then_with(|| a.x.partial_cmp(&b.x).unwrap_or(std::cmp::Ordering::Equal))
        });
        v
    }

    /// Penalised objective of the global stage.
    pub fn penalised(&self, e: &Evaluation) -> f64 {
        if !e.objective.is_finite() {
            return 1e9;
        }
        e.objective + self.penalty() * e.violation
    }

    /// Penalty weight: large against the objective's scale.
    pub fn penalty(&self) -> f64 {
        let w = &self.design.weights;
        100.0 * (1.0 + w.peak_amp + w.jump_width + w.impact_width)
    }
}
