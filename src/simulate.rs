//! Time-domain integration of the 7-DOF equations (MODEL.md §2): placeholder, being written.
