//! The memory budget (issue 16, item 2): runs that would not fit are refused up front with a clear message,
//! never aborted by a failed allocation, and the estimate in the report is within 25 % of the measured peak.

use super::util::{TempDir, hollowface};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A relief input that needs no shared data: the tetrahedron with given weights (one per vertex).
fn tetra(tmp: &TempDir) -> (String, String) {
    let mesh = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/tetra.obj");
    let weights = tmp.join("weights.txt");
    std::fs::write(&weights, "0\n0.3\n0.6\n1\n").unwrap();
    (mesh.display().to_string(), weights.display().to_string())
}

fn relief_args<'a>(mesh: &'a str, weights: &'a str, resolution: &'a str, out: &'a str) -> Vec<&'a str> {
    vec!["relief", "--mesh", mesh, "--weights", weights, "--resolution", resolution, "-o", out]
}

/// Runs the binary under an address-space limit (`ulimit -v`, in KiB) set by the shell.
fn under_address_limit(dir: &Path, kib: u64, args: &[&str]) -> Output {
    Command::new("sh")
        .current_dir(dir)
        .arg("-c")
        .arg(format!("ulimit -v {kib} && exec \"$0\" \"$@\""))
        .arg(env!("CARGO_BIN_EXE_hollowface"))
        .args(args)
        .output()
        .unwrap()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Exit code 1, one clear message with the figures and the option to lower, no abort and no output.
fn check_refused(out: &Output, option: &str, output: &Path) {
    let text = stderr(out);
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(text.contains("error: not enough memory for "), "{text}");
    assert!(text.contains(option) && text.contains("needs about") && text.contains("is available"), "{text}");
    assert!(
        !text.contains("memory allocation") && !text.contains("backtrace") && !text.contains("panicked"),
        "{text}"
    );
    let left = std::fs::read_dir(output).map(|d| d.count()).unwrap_or(0);
    assert_eq!(left, 0, "a refused run leaves no output in {}", output.display());
}

#[test]
fn a_relief_beyond_the_address_space_limit_is_refused_not_aborted() {
    let tmp = TempDir::new("memory-as");
    let (mesh, weights) = tetra(&tmp);
    let out = under_address_limit(tmp.path(), 1 << 20, &relief_args(&mesh, &weights, "4096", "big"));
    check_refused(&out, "--resolution", &tmp.join("big"));
    assert!(stderr(&out).contains("ulimit -v"), "{}", stderr(&out));
    // A grid that fits runs under the same limit.
    let out = under_address_limit(tmp.path(), 1 << 20, &relief_args(&mesh, &weights, "512", "small"));
    assert!(out.status.success(), "{}", stderr(&out));
}

#[test]
fn max_memory_refuses_every_grid_command_with_its_option() {
    let tmp = TempDir::new("memory-max");
    let (mesh, weights) = tetra(&tmp);
    let mut args = relief_args(&mesh, &weights, "1024", "refused");
    args.extend(["--max-memory", "50M"]);
    let out = hollowface(tmp.path(), &args);
    check_refused(&out, "--resolution", &tmp.join("refused"));
    assert!(stderr(&out).contains("raise --max-memory"), "{}", stderr(&out));
    // The environment variable does the same.
    let out = Command::new(env!("CARGO_BIN_EXE_hollowface"))
        .current_dir(tmp.path())
        .env("HOLLOWFACE_MAX_MEMORY", "50M")
        .args(relief_args(&mesh, &weights, "1024", "refused-env"))
        .output()
        .unwrap();
    check_refused(&out, "--resolution", &tmp.join("refused-env"));
    // A relief that fits, then print and preview of it refused below their estimates.
    let out = hollowface(tmp.path(), &relief_args(&mesh, &weights, "256", "rel"));
    assert!(out.status.success(), "{}", stderr(&out));
    let out = hollowface(
        tmp.path(),
        &["print", "rel", "--profile", "prusa-mk4", "-o", "p/out.stl", "--max-memory", "1M"],
    );
    check_refused(&out, "--resolution", &tmp.join("p"));
    let out = hollowface(tmp.path(), &["preview", "rel", "-o", "pv", "--max-memory", "1M"]);
    check_refused(&out, "--size", &tmp.join("pv"));
    let out = hollowface(tmp.path(), &["papercraft", "rel", "-o", "pc", "--max-memory", "1M"]);
    check_refused(&out, "--resolution", &tmp.join("pc"));
    for bad in ["2X", "0", "1.5.2G"] {
        let out = hollowface(tmp.path(), &["--max-memory", bad, "profiles"]);
        assert_eq!(out.status.code(), Some(1), "{bad}: {}", stderr(&out));
        assert!(stderr(&out).contains("memory size"), "{bad}: {}", stderr(&out));
    }
}

/// The report's estimate against the peak the run measured on itself (`VmHWM`, the kernel's high-water mark
/// of its resident memory: a child's `getrusage` figures would count the test process it was forked from).
fn check_estimate(what: &str, out: &Output) {
    assert!(out.status.success(), "{what}: {}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let Some(peak) = report["memory"]["peak_bytes"].as_u64() else {
        eprintln!("skipping the estimate check of {what}: no peak measured on this system");
        return;
    };
    let estimate = report["memory"]["estimate_bytes"].as_u64().unwrap() as f64;
    assert!(report["memory"]["limit_bytes"].as_u64().is_some() || !cfg!(target_os = "linux"), "{report}");
    let ratio = estimate / peak as f64;
    eprintln!("{what}: estimate {estimate:.0} B, measured peak {peak} B, ratio {ratio:.3}");
    assert!(
        (0.75..=1.25).contains(&ratio),
        "{what}: estimate {estimate} is not within 25 % of the peak {peak}"
    );
}

#[test]
fn the_estimates_are_within_a_quarter_of_the_measured_peaks() {
    let tmp = TempDir::new("memory-peak");
    let (mesh, weights) = tetra(&tmp);
    let args = [&["--json"][..], &relief_args(&mesh, &weights, "1024", "rel")].concat();
    check_estimate("relief at 1024", &hollowface(tmp.path(), &args));
    let rel: PathBuf = tmp.join("rel");
    let rel = rel.display().to_string();
    let args = ["--json", "print", &rel, "--profile", "prusa-mk4", "-o", "p/out.stl"];
    check_estimate("print at 1024", &hollowface(tmp.path(), &args));
    let args = ["--json", "preview", &rel, "--angles", "-10,0,10", "-o", "pv"];
    check_estimate("preview at 1024", &hollowface(tmp.path(), &args));
    // The flat print: its solves and its poster at the paper's resolution, on A4 and on A3.
    let args = [&relief_args(&mesh, &weights, "1024", "flat-rel")[..], &["--mode", "flat"]].concat();
    assert!(hollowface(tmp.path(), &args).status.success());
    for (paper, size) in [("a4", None), ("a3", Some("180"))] {
        let mut args = vec!["--json", "flat", "flat-rel", "--paper", paper, "-o", "fl"];
        args.extend(size.map(|mm| ["--height-mm", mm]).into_iter().flatten());
        check_estimate(&format!("flat at 1024 on {paper}"), &hollowface(tmp.path(), &args));
    }
    let out = hollowface(tmp.path(), &["flat", "flat-rel", "-o", "fl-refused", "--max-memory", "20M"]);
    check_refused(&out, "--height-mm", &tmp.join("fl-refused"));
}
