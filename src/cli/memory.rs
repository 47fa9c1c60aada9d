//! The memory budget at the command line: `--max-memory` (or `HOLLOWFACE_MAX_MEMORY`) and the system's limits,
//! checked against a command's estimate before its big stage.

use hollowface::budget::{Estimate, MemoryLimit, check, parse_size};
use hollowface::{Error, ErrorKind};
use serde_json::Value;
use std::sync::OnceLock;

static MAX_MEMORY: OnceLock<Option<u64>> = OnceLock::new();

/// Records `--max-memory` for the run (called once, by `main`).
pub fn set_max_memory(bytes: Option<u64>) {
    let _ = MAX_MEMORY.set(bytes);
}

/// The limits that apply: the system's, and `--max-memory` or else `HOLLOWFACE_MAX_MEMORY`.
fn limits() -> anyhow::Result<Vec<MemoryLimit>> {
    let mut limits = hollowface::io::memory::memory_limits();
    if let Some(bytes) = MAX_MEMORY.get().copied().flatten() {
        limits.push(MemoryLimit::new(bytes, "--max-memory"));
    } else if let Ok(text) = std::env::var("HOLLOWFACE_MAX_MEMORY") {
        let bytes = parse_size(&text).map_err(|e| {
            Error::new(ErrorKind::InvalidOptions, format!("HOLLOWFACE_MAX_MEMORY: {e}, or unset it"))
        })?;
        limits.push(MemoryLimit::new(bytes, "--max-memory (from HOLLOWFACE_MAX_MEMORY)"));
    }
    Ok(limits)
}

/// Refuses the run when `estimate` exceeds the memory available; else the budget for the report (`memory`).
pub fn check_budget(estimate: Estimate) -> anyhow::Result<Value> {
    let report = check(&estimate, &limits()?)?;
    Ok(serde_json::to_value(report)?)
}

/// The budget with the peak resident memory measured so far (`peak_bytes`), for the report at a run's end.
pub fn with_peak(mut memory: Value) -> Value {
    if let Value::Object(map) = &mut memory {
        map.insert("peak_bytes".into(), hollowface::io::memory::peak_resident_bytes().into());
    }
    memory
}
