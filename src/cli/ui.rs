//! Terminal feedback: one summary line per stage on standard error, and a spinner or a progress bar of
//! steps while a stage runs (drawn only when standard error is a terminal).
//!
//! Every line goes through [`outln!`] (standard output) or [`errln!`] (standard error), which ignore a
//! closed stream: `hollowface demo 2>&1 | head -1` must not panic once `head` has gone, and the command
//! ends with its own exit code.

/// Writes a line to standard output; a closed or failing stream is ignored (unlike `println!`, which panics).
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), $($arg)*);
    }};
}

/// Writes a line to standard error; a closed or failing stream is ignored (unlike `eprintln!`, which panics).
macro_rules! errln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr().lock(), $($arg)*);
    }};
}

pub(crate) use {errln, outln};

use hollowface::Warning;
use indicatif::{ProgressBar, ProgressStyle};
use std::time::{Duration, Instant};

pub struct Ui {
    pub quiet: bool,
}

pub struct Stage {
    name: &'static str,
    started: Instant,
    spinner: Option<ProgressBar>,
    quiet: bool,
}

impl Ui {
    /// A stage of `steps` steps shown as a progress bar (its message set by [`Stage::step`]).
    pub fn steps(&self, name: &'static str, steps: u64) -> Stage {
        let spinner = (!self.quiet).then(|| {
            let bar = ProgressBar::new(steps);
            bar.set_style(
                ProgressStyle::with_template("{msg:<48} [{bar:24}] {pos}/{len} {elapsed}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar())
                    .progress_chars("=> "),
            );
            bar.enable_steady_tick(Duration::from_millis(120));
            bar
        });
        Stage { name, started: Instant::now(), spinner, quiet: self.quiet }
    }

    pub fn stage(&self, name: &'static str, doing: &str) -> Stage {
        let spinner = (!self.quiet).then(|| {
            let bar = ProgressBar::new_spinner();
            bar.set_style(
                ProgressStyle::with_template("{spinner} {msg} {elapsed}")
                    .unwrap_or_else(|_| ProgressStyle::default_spinner()),
            );
            bar.set_message(format!("{name:<8} {doing}"));
            bar.enable_steady_tick(Duration::from_millis(120));
            bar
        });
        Stage { name, started: Instant::now(), spinner, quiet: self.quiet }
    }

    pub fn warnings(&self, warnings: &[Warning]) {
        if !self.quiet {
            for w in warnings {
                errln!("warning: {w}");
            }
        }
    }
}

impl Stage {
    /// Moves a progress bar to step `index` (0-based), saying what it does.
    pub fn step(&self, index: u64, doing: &str) {
        if let Some(s) = &self.spinner {
            s.set_position(index);
            s.set_message(format!("{:<8} {doing}", self.name));
        }
    }

    pub fn done(self, summary: String) {
        if let Some(s) = &self.spinner {
            s.finish_and_clear();
        }
        if !self.quiet {
            errln!("{:<8} {summary} ({:.2} s)", self.name, self.started.elapsed().as_secs_f64());
        }
    }
}

impl Drop for Stage {
    fn drop(&mut self) {
        if let Some(s) = &self.spinner {
            s.finish_and_clear();
        }
    }
}
