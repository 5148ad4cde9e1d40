//! Design optimisation (MODEL.md §4–6).
pub mod subproblem;
