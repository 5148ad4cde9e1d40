//! `optimise` (docs/model.md §12): the search proposes designs, the multi-harmonic form decides
//! their backlash, time integration confirms; the outcome carries everything a report needs
//! (the data of its pictures: [`super::pictures::pictures`]).

use super::decide::{decide, Decision, Proposal};
use super::search::{global_search, local_refine, Evaluation, Evaluator, HistoryEntry};
use super::{Band, DesignConfig};
use crate::model::{Model, Param};
use crate::response::SweepConfig;
use serde::Serialize;

/// What `optimise` concluded.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// A design decided and confirmed.
    Recommended,
    /// A robust backlash was found, but time integration did not confirm the design.
    Unverified,
    /// No candidate has a robust safe backlash.
    Infeasible,
}

/// One proposal of the search and what the decision made of it.
#[derive(Clone, Debug, Serialize)]
pub struct Candidate {
    /// The proposal, as the search judged it (search form, worst case over the scenarios).
    pub proposal: Evaluation,
    /// The decided design (the proposal with the recommended backlash), if any.
    pub decided: Option<Vec<f64>>,
    pub status: Status,
    pub note: String,
}

/// The outcome of [`optimise`].
#[derive(Clone, Debug, Serialize)]
pub struct Outcome {
    pub status: Status,
    /// The design variables of the recommended design (b decided), in `variables` order.
    pub recommended: Option<Vec<f64>>,
    /// The decision on the recommended candidate (or on the last one tried).
    pub decision: Option<Decision>,
    /// The design the decision is about (recommended, else the last candidate).
    pub design: Vec<f64>,
    pub candidates: Vec<Candidate>,
    /// The search's best proposal.
    pub best: Evaluation,
    pub history: Vec<HistoryEntry>,
    /// Sweeps of the search (search form) and of the decisions and pictures (deciding form).
    pub search_sweeps: usize,
    pub decision_sweeps: usize,
}

/// Search, decide, confirm (docs/model.md §12). `progress` receives a line per stage.
pub fn optimise(
    model: &Model,
    sweep: &SweepConfig,
    band: &Band,
    d: &DesignConfig,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<Outcome, String> {
    band.check_inside(sweep).map_err(|e| e.to_string())?;
    let ev = Evaluator::new(model, sweep, *band, d);
    let mut history = Vec::new();
    progress(&format!("search ({} form proposes)", d.form.name()));
    let g = global_search(&ev, &mut history)?;
    let scale: Vec<f64> = d.variables.iter().map(|v| v.upper - v.lower).collect();
    let far = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .zip(&scale)
            .any(|((x, y), s)| (x - y).abs() > 0.05 * s)
    };
    let b_index = d.variables.iter().position(|v| v.param == Param::B);
    let mut tried: Vec<Vec<f64>> = Vec::new();
    let mut candidates = Vec::new();
    let mut decided: Option<(Vec<f64>, Decision)> = None;
    let mut decision_sweeps = 0;
    let mut start = Some(g);
    for k in 0..d.candidates {
        let Some(x0) = start.take() else { break };
        progress(&format!("local refinement, candidate {}", k + 1));
        let x = local_refine(&ev, &x0, &format!("local {}", k + 1), &mut history);
        tried.push(x0);
        tried.push(x.clone());
        progress(&format!(
            "decision (AFT, H = {}) and time integration, candidate {}",
            d.verify_harmonics,
            k + 1
        ));
        let m = ev.model_at(&x);
        let proposal = Proposal {
            model: &m,
            b_range: d.b_scan(m.b),
            fixed_b: b_index.is_none().then_some(m.b),
        };
        let dec = decide(&proposal, sweep, band, d);
        decision_sweeps += dec.ranges.evaluations;
        let design = dec.recommendation.as_ref().map(|r| {
            let mut y = x.clone();
            if let Some(i) = b_index {
                y[i] = r.b;
            }
            y
        });
        let (status, note) = match (&dec.recommendation, dec.verified) {
            (Some(r), true) => (Status::Recommended, r.explanation.clone()),
            (Some(_), false) => (Status::Unverified, dec.notes.join("; ")),
            (None, _) => (
                Status::Infeasible,
                dec.binding
                    .as_ref()
                    .map(|b| b.explanation.clone())
                    .unwrap_or_default(),
            ),
        };
        candidates.push(Candidate {
            proposal: ev.eval(&x),
            decided: design.clone(),
            status,
            note,
        });
        let done = status == Status::Recommended;
        decided = Some((design.unwrap_or(x), dec));
        if done {
            break;
        }
        // Next start: the best-ranked proposal far from everything tried.
        start = ev
            .ranked()
            .into_iter()
            .find(|c| c.metrics.is_some() && tried.iter().all(|t| far(&c.x, t)))
            .map(|c| c.x);
    }
    let ranked = ev.ranked();
    let best = ranked
        .first()
        .cloned()
        .ok_or("the search evaluated no design")?;
    let status = candidates
        .iter()
        .map(|c| c.status)
        .find(|s| *s == Status::Recommended)
        .or_else(|| {
            candidates
                .iter()
                .any(|c| c.status == Status::Unverified)
                .then_some(Status::Unverified)
        })
        .unwrap_or(Status::Infeasible);
    let (design, decision) = match decided {
        Some((x, dec)) => (x, Some(dec)),
        None => (best.x.clone(), None),
    };
    Ok(Outcome {
        status,
        recommended: (status == Status::Recommended).then(|| design.clone()),
        decision,
        design,
        candidates,
        best,
        history,
        search_sweeps: ev.sweeps(),
        decision_sweeps,
    })
}
