//! Papercraft: nets of the shared meshes and of generated ones (cube, open grid, holes), checked by
//! independent tests: every face once, 3-D edge lengths, refolding, geo overlaps, tabs and labels, SVG.

mod command;
mod common;
mod cutters;
mod features;
mod inputs;
mod labels;
mod net;
mod overview;
