//! Terminal feedback: one summary line per stage on standard error, and a spinner while a stage runs
//! (drawn only when standard error is a terminal).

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
                eprintln!("warning: {w}");
            }
        }
    }
}

impl Stage {
    pub fn done(self, summary: String) {
        if let Some(s) = &self.spinner {
            s.finish_and_clear();
        }
        if !self.quiet {
            eprintln!("{:<8} {summary} ({:.2} s)", self.name, self.started.elapsed().as_secs_f64());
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
