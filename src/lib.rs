//! gearopt: nonlinear dynamics and design of straight bevel gear pairs with backlash.
//!
//! The physics and numerics are those of the project's model document, `docs/model.md`, cited
//! by section in every doc comment. The pipeline, one module per stage:
//!
//! | stage | module |
//! |---|---|
//! | problem files, `--set` and flag overrides, one validation pass | [`config`] ([`check`] holds the range-error type, [`budget`] the bound on a request's work) |
//! | physical gear pairs → non-dimensional model, and back | [`units`] |
//! | the 7-DOF model and its structure | [`model`] |
//! | harmonic balance (first-order and AFT forms, condensation) | [`hbm`] |
//! | nonlinear solvers, pseudo-arc-length continuation, event location | [`solver`], [`continuation`] |
//! | Floquet exponents by Hill's method, continued along a branch | [`stability`] |
//! | impact index and state `n/I` | [`impact`] |
//! | frequency response: the sweep pipeline and its queries | [`response`] |
//! | solution-domain maps | [`map`] |
//! | time integration, Floquet multipliers, ramps | [`timedomain`] |
//! | harmonic balance against time integration | [`crosscheck`] |
//! | design: safe ranges, recommendation, optimisation | [`design`] |
//! | batch trade studies | [`study`] |
//! | output files (CSV, JSON, Markdown) and pictures' data; pictures; atomic writes | [`report`], [`plot`], [`io`] |
//!
//! The library prints nothing and writes files only through [`io`]; the `gearopt` binary parses
//! the command line, calls the library and writes its reports. What a user of the library
//! needs is re-exported here.
//!
//! ```
//! use gearopt::{decide, load_problem, sweep, Form, Proposal};
//! use std::path::Path;
//!
//! let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/paper.toml");
//! let problem = load_problem(&path, &["model.fpm=0.6".into()]).unwrap();
//! // The first-order frequency response of the paper's pair: its folds and jumps.
//! let r = sweep(&problem.model, &problem.sweep).unwrap();
//! assert!(!r.folds.is_empty());
//! // The states n/I at Ω = 0.55 on the branch.
//! let states = gearopt::response::state_at(std::slice::from_ref(&r), 0.55);
//! assert!(states.n >= 1);
//! // A multi-harmonic sweep of the same pair.
//! let mut cfg = problem.sweep.clone();
//! cfg.form = Form::aft(5);
//! assert!(sweep(&problem.model, &cfg).unwrap().peak.is_some());
//! # let _ = (decide, Proposal { model: &problem.model, b_range: (0.1, 2.0), fixed_b: None });
//! ```

pub mod budget;
pub mod check;
pub mod config;
pub mod continuation;
pub mod crosscheck;
pub mod design;
pub mod grid;
pub mod hbm;
pub mod impact;
pub mod io;
pub mod linalg;
pub mod map;
pub mod model;
pub mod plot;
pub mod report;
pub mod response;
pub mod solver;
pub mod stability;
pub mod study;
pub mod timedomain;
pub mod units;

pub use check::RangeError;
pub use config::{load_problem, load_problem_with, parse_problem, Override, Problem, ProblemError};
pub use design::{decide, optimise, Band, Decision, DesignConfig, Outcome, Proposal, Status};
pub use hbm::{Form, Hbm};
pub use impact::{Impact, State};
pub use map::{domain_map, DomainMap, MapConfig};
pub use model::{Model, Param};
pub use response::{sweep, FrequencyResponse, Solution, SweepConfig, SweepError};
pub use study::Study;
pub use timedomain::{steady_state, Simulator, SteadySettings, SteadyState};
pub use units::{Conversion, GearPair, Scales};
