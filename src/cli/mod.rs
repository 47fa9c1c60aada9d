//! The command line: flag parsing, the commands, terminal feedback.

pub mod args;
pub mod clip;
pub mod face_space;
pub mod flat;
pub mod interrupt;
pub mod memory;
pub mod papercraft;
pub mod portrait;
pub mod preview;
pub mod print;
pub mod profiles;
pub mod relief;
pub mod ui;
