//! The `hollowface` command. Glue only: parse flags, run the library's stages, write files, report.
//! Exit codes: 0 success, 1 bad input (a file, an option), 2 internal error.

mod cli;

use clap::Parser;
use cli::args::{Cli, Command};
use std::io::Write;
use std::process::ExitCode;

/// The error and its causes, each once: a hollowface error already ends with its cause's text, which
/// `{:#}` would print a second time.
fn message(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let part = cause.to_string();
        if !text.contains(&part) {
            if !text.is_empty() {
                text.push_str(": ");
            }
            text.push_str(&part);
        }
    }
    text
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 1 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    cli::interrupt::handle_interrupts();
    cli::memory::set_max_memory(cli.max_memory);
    let ui = cli::ui::Ui { quiet: cli.quiet };
    let result = match &cli.command {
        Command::Relief(args) => cli::relief::run_relief(args, &ui),
        Command::Preview(args) => cli::preview::run_preview(args, &ui),
        Command::Demo(args) => cli::relief::run_demo(args, &ui),
        Command::Profiles(args) => cli::profiles::run_profiles(args, &ui),
        Command::Print(args) => cli::print::run_print(args, &ui),
        Command::Flat(args) => cli::flat::run_flat(args, &ui),
        Command::Papercraft(args) => cli::papercraft::run_papercraft(args, &ui),
        Command::FaceSpace(args) => cli::face_space::run_face_space(args, &ui),
        Command::Portrait(args) => cli::portrait::run_portrait(args, &ui),
    };
    match result {
        Ok(report) => {
            if cli.json {
                let mut stdout = std::io::stdout().lock();
                let text = serde_json::to_string_pretty(&report).unwrap_or_default();
                // A closed pipe (`| head`) is not an error.
                let _ = writeln!(stdout, "{text}");
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            cli::ui::errln!("error: {}", message(&e));
            let bad_input = match e.downcast_ref::<hollowface::Error>() {
                Some(err) => err.is_bad_input(),
                None => e.downcast_ref::<std::io::Error>().is_some(),
            };
            ExitCode::from(if bad_input { 1 } else { 2 })
        }
    }
}
