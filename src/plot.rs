//! Plots (PNG and SVG, rendered in memory): placeholder, being written.
