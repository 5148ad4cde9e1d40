//! Trust-region subproblem solved with clarabel: placeholder, being written.
