//! `hollowface profiles`: the shipped profiles, or the check of a user's file.

use super::args::ProfilesArgs;
use super::ui::Ui;
use anyhow::Result;
use hollowface::io::profile::{builtin_profiles, decode_profile};
use hollowface::profile::Profile;
use serde_json::{Value, json};

fn describe(p: &Profile) -> Value {
    let details = match p {
        Profile::Printer(x) => serde_json::to_value(x).unwrap_or(Value::Null),
        Profile::Surface(x) => serde_json::to_value(x).unwrap_or(Value::Null),
        Profile::Paper(x) => serde_json::to_value(x).unwrap_or(Value::Null),
    };
    json!({ "id": p.id(), "kind": p.kind(), "name": p.name(), "summary": p.summary(), "details": details })
}

pub fn run_profiles(args: &ProfilesArgs, ui: &Ui) -> Result<Value> {
    let profiles = match &args.check {
        Some(path) => {
            let text = hollowface::io::fs::read_text(path)?;
            vec![decode_profile(&text, &path.display().to_string())?]
        }
        None => builtin_profiles()?,
    };
    if !ui.quiet {
        for p in &profiles {
            // The list is the command's output, so it goes to standard output.
            super::ui::outln!("{:<20} {:<8} {:<28} {}", p.id(), p.kind(), p.name(), p.summary());
        }
        if let Some(path) = &args.check {
            super::ui::outln!("{} is a valid {} profile", path.display(), profiles[0].kind());
        }
    }
    Ok(json!({ "profiles": profiles.iter().map(describe).collect::<Vec<_>>() }))
}
