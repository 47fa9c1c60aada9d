//! SIGINT, SIGTERM and SIGHUP: the run's staging folders are removed (after a swap in progress has finished)
//! and the process exits with 128 + the signal's number, so an interrupt never leaves half an output set.

/// Starts the thread that waits for an interrupt.
pub fn handle_interrupts() {
    #[cfg(unix)]
    {
        use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
        use std::io::Write;
        let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else { return };
        std::thread::spawn(move || {
            if let Some(signal) = signals.forever().next() {
                hollowface::io::output::abandon_all();
                let _ = writeln!(std::io::stderr(), "\ninterrupted: no partial output was left");
                std::process::exit(128 + signal);
            }
        });
    }
}
