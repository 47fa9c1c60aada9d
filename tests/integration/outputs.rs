//! Output sets as transactions, on the written files: a failed or interrupted re-run leaves the earlier output
//! byte for byte, no staging debris survives, inputs are never outputs, planted links are left alone, and two
//! runs into one folder each leave a whole set.

use super::obj_path;
use super::util::{TempDir, hollowface};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Every entry below `dir` (hidden ones too) with its bytes, sorted; folders end in `/`.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let rel = e.path().strip_prefix(dir).unwrap().display().to_string();
            let t = e.file_type().unwrap();
            if t.is_dir() {
                stack.push(e.path());
                out.push((rel + "/", Vec::new()));
            } else if t.is_symlink() {
                out.push((rel, std::fs::read_link(e.path()).unwrap().display().to_string().into_bytes()));
            } else if !t.is_file() {
                out.push((rel, b"(special)".to_vec()));
            } else {
                out.push((rel, std::fs::read(e.path()).unwrap()));
            }
        }
    }
    out.sort();
    out
}

/// The staging folders left anywhere below `dir`.
fn debris(dir: &Path) -> Vec<String> {
    snapshot(dir).into_iter().map(|(n, _)| n).filter(|n| n.contains(".hollowface-staging-")).collect()
}

fn names(dir: &Path) -> Vec<String> {
    snapshot(dir).into_iter().map(|(n, _)| n).collect()
}

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A quick relief of the textured quad (given weights) at `resolution`, into `out`.
fn quad_relief(tmp: &TempDir, resolution: usize, out: &str) -> std::process::Output {
    let (mesh, weights) = (obj_path("quad_textured.obj"), obj_path("quad_weights.txt"));
    let r = resolution.to_string();
    hollowface(tmp.path(), &["relief", "--mesh", &mesh, "--weights", &weights, "--resolution", &r, "-o", out])
}

/// The demo started in the background with a pause after each staged file.
fn slow_demo(tmp: &TempDir, out: &str, delay_ms: u32) -> Child {
    Command::new(env!("CARGO_BIN_EXE_hollowface"))
        .current_dir(tmp.path())
        .args(["demo", "-q", "--resolution", "96", "-o", out])
        .env("HOLLOWFACE_TEST_WRITE_DELAY_MS", delay_ms.to_string())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Waits until a staging folder below `dir` holds at least `files` files; returns its path.
fn wait_for_staging(dir: &Path, files: usize) -> PathBuf {
    let started = Instant::now();
    loop {
        for (name, _) in snapshot(dir) {
            if let Some(at) = name.find(".hollowface-staging-") {
                let root = dir.join(name[..at].to_string() + name[at..].split('/').next().unwrap());
                if snapshot(&root).iter().filter(|(n, _)| !n.ends_with('/')).count() >= files {
                    return root;
                }
            }
        }
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "no staging folder with {files} files appeared"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn signal(child: &Child, name: &str) {
    let status = Command::new("kill").args([&format!("-{name}"), &child.id().to_string()]).status().unwrap();
    assert!(status.success());
}

#[cfg(unix)]
#[test]
fn a_failing_rerun_leaves_the_earlier_output_byte_identical() {
    let tmp = TempDir::new("failing-rerun");
    let out = hollowface(tmp.path(), &["demo", "-q", "--resolution", "96", "-o", "d"]);
    assert!(out.status.success(), "{}", stderr(&out));
    std::fs::write(tmp.join("d").join("my notes.txt"), "mine").unwrap();
    let before = snapshot(tmp.path());
    // Files over 800 kB fail (EFBIG, as on a full disk): the relief's own files are written, the sweep is not.
    let script = "trap '' XFSZ; ulimit -f 800; exec \"$0\" demo -q --resolution 128 -o d";
    let out = Command::new("bash")
        .current_dir(tmp.path())
        .args(["-c", script, env!("CARGO_BIN_EXE_hollowface")])
        .output()
        .unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("cannot write") && err.contains("sweep.gif"), "{err}");
    assert_eq!(snapshot(tmp.path()), before, "the earlier output changed");
}

#[cfg(unix)]
#[test]
fn sigint_mid_write_leaves_the_earlier_output_and_no_debris() {
    let tmp = TempDir::new("sigint");
    let out = hollowface(tmp.path(), &["demo", "-q", "--resolution", "96", "-o", "d"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let before = snapshot(tmp.path());
    for (sig, code) in [("INT", 130), ("TERM", 143)] {
        let child = slow_demo(&tmp, "d", 100);
        wait_for_staging(&tmp.join("d"), 4);
        signal(&child, sig);
        let out = child.wait_with_output().unwrap();
        assert_eq!(out.status.code(), Some(code), "SIG{sig}: {}", stderr(&out));
        assert!(stderr(&out).contains("interrupted"), "{}", stderr(&out));
        assert_eq!(snapshot(tmp.path()), before, "SIG{sig} changed the earlier output");
    }
    // A new folder interrupted while computing is never created.
    let child = slow_demo(&tmp, "new/d", 0);
    std::thread::sleep(Duration::from_millis(300));
    signal(&child, "INT");
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", stderr(&out));
    assert_eq!(snapshot(tmp.path()), before);
}

#[cfg(unix)]
#[test]
fn a_killed_runs_staging_is_removed_by_the_next_run() {
    let tmp = TempDir::new("killed");
    let child = slow_demo(&tmp, "d", 100);
    let staging = wait_for_staging(tmp.path(), 3);
    signal(&child, "KILL");
    let _ = child.wait_with_output().unwrap();
    assert!(staging.exists(), "SIGKILL cannot be handled: the staging folder stays until the next run");
    assert!(!tmp.join("d").exists(), "the folder appears only when complete");
    let out = hollowface(tmp.path(), &["demo", "-q", "--resolution", "96", "-o", "d"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(debris(tmp.path()), Vec::<String>::new());
    assert!(tmp.join("d").join("report.json").is_file());
}

#[test]
fn outputs_never_replace_inputs() {
    let tmp = TempDir::new("inputs");
    let out = quad_relief(&tmp, 48, "rel");
    assert!(out.status.success(), "{}", stderr(&out));
    std::fs::copy(tmp.join("rel").join("height.png"), tmp.join("h.png")).unwrap();
    let m = tmp.join("m");
    std::fs::create_dir(&m).unwrap();
    std::fs::copy(tmp.join("rel").join("relief.obj"), m.join("relief.obj")).unwrap();
    let obj = std::fs::read_to_string(tmp.join("rel").join("relief.obj")).unwrap();
    let vertices = obj.lines().filter(|l| l.starts_with("v ")).count();
    let weights: String = (0..vertices).map(|k| if k % 2 == 0 { "0\n" } else { "1\n" }).collect();
    std::fs::write(m.join("weights.txt"), weights).unwrap();
    let before = snapshot(tmp.path());
    let cases: [(&[&str], &str); 3] = [
        (&["print", "rel", "--profile", "prusa-mk4", "-o", "rel/relief.stl"], "relief.json"),
        (&["print", "h.png", "--profile", "prusa-mk4", "--depth-mm", "2", "-o", "h.png"], "h.png"),
        (
            &[
                "relief",
                "--mesh",
                "m/relief.obj",
                "--weights",
                "m/weights.txt",
                "--resolution",
                "32",
                "-o",
                "m",
            ],
            "m/",
        ),
    ];
    for (args, needle) in cases {
        let out = hollowface(tmp.path(), args);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains("one of this run's inputs") && err.contains(needle), "{args:?}: {err}");
        assert_eq!(snapshot(tmp.path()), before, "{args:?} changed a file");
    }
    // Beside the relief under another name is fine, and leaves the relief as it was.
    let out = hollowface(tmp.path(), &["print", "rel", "--profile", "prusa-mk4", "-o", "rel/bunny.stl"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let out = hollowface(tmp.path(), &["print", "rel", "--profile", "prusa-mk4", "-o", "rel/bunny.stl"]);
    assert!(out.status.success(), "a re-run replaces its own print: {}", stderr(&out));
    for name in ["relief.json", "height.png"] {
        assert_eq!(
            std::fs::read(tmp.join("rel").join(name)).unwrap(),
            before_file(&before, &format!("rel/{name}"))
        );
    }
}

fn before_file(snap: &[(String, Vec<u8>)], name: &str) -> Vec<u8> {
    snap.iter().find(|(n, _)| n == name).map(|(_, b)| b.clone()).unwrap()
}

#[cfg(unix)]
#[test]
fn planted_links_and_special_files_are_left_untouched() {
    let tmp = TempDir::new("links");
    let out = quad_relief(&tmp, 48, "rel");
    assert!(out.status.success(), "{}", stderr(&out));
    std::fs::write(tmp.join("victim"), "precious").unwrap();
    let victim = tmp.join("victim");
    // Links at the old probe and temporary names are not ours: a re-run succeeds and leaves them.
    for name in [".hollowface-write-test", ".report.json.tmp-1234", ".hollowface-staging-1-planted"] {
        std::os::unix::fs::symlink(&victim, tmp.join("rel").join(name)).unwrap();
    }
    let out = quad_relief(&tmp, 56, "rel");
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
    assert!(std::fs::symlink_metadata(tmp.join("rel").join(".hollowface-write-test")).unwrap().is_symlink());
    // A link, a FIFO or a folder at an output name: refused by name, at once, and nothing changes.
    let before = snapshot(tmp.path());
    std::fs::remove_file(tmp.join("rel").join("heat_w.png")).unwrap();
    std::os::unix::fs::symlink(&victim, tmp.join("rel").join("heat_w.png")).unwrap();
    let planted = snapshot(tmp.path());
    let out = quad_relief(&tmp, 64, "rel");
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("heat_w.png") && err.contains("symbolic link"), "{err}");
    assert_eq!(snapshot(tmp.path()), planted);
    assert_ne!(planted, before);
    let fifo = tmp.join("fifo.stl");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let started = Instant::now();
    let out = hollowface(tmp.path(), &["print", "rel", "--profile", "prusa-mk4", "-o", "fifo.stl"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("fifo.stl") && err.contains("FIFO"), "{err}");
    assert!(started.elapsed() < Duration::from_secs(30));
    let dangling = tmp.join("dangling");
    std::os::unix::fs::symlink(tmp.join("nowhere"), &dangling).unwrap();
    let out = quad_relief(&tmp, 48, "dangling");
    assert!(stderr(&out).contains("symbolic link to nothing"), "{}", stderr(&out));
    // The planted link that looks like a staging folder is not one: it stays, and nothing else is left.
    assert_eq!(debris(tmp.path()), ["rel/.hollowface-staging-1-planted"]);
}

#[test]
fn a_rerun_removes_its_own_earlier_files_and_nothing_else() {
    let tmp = TempDir::new("stale");
    let out = quad_relief(&tmp, 48, "rel");
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(tmp.join("rel").join("albedo.png").is_file() && tmp.join("rel").join("relief.mtl").is_file());
    std::fs::write(tmp.join("rel").join("notes.txt"), "mine").unwrap();
    // The same folder from an uncoloured mesh: the texture files of the earlier run go, the user's file stays.
    std::fs::write(tmp.join("w.txt"), "0\n0\n1\n1\n").unwrap();
    let tetra = obj_path("tetra.obj");
    let out = hollowface(
        tmp.path(),
        &["relief", "--mesh", &tetra, "--weights", "w.txt", "--resolution", "48", "-o", "rel"],
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let files = names(&tmp.join("rel"));
    assert!(
        !files.contains(&"albedo.png".to_string()) && !files.contains(&"relief.mtl".to_string()),
        "{files:?}"
    );
    assert!(
        files.contains(&"notes.txt".to_string()) && files.contains(&"height.png".to_string()),
        "{files:?}"
    );
}

#[test]
fn concurrent_runs_into_one_folder_each_leave_a_whole_set() {
    let tmp = TempDir::new("concurrent");
    let (mesh, weights) = (obj_path("quad_textured.obj"), obj_path("quad_weights.txt"));
    let runs: Vec<Child> = [40, 48, 56, 64, 72, 80]
        .iter()
        .map(|r| {
            Command::new(env!("CARGO_BIN_EXE_hollowface"))
                .current_dir(tmp.path())
                .args([
                    "relief",
                    "-q",
                    "--mesh",
                    &mesh,
                    "--weights",
                    &weights,
                    "--resolution",
                    &r.to_string(),
                ])
                .args(["-o", "rel"])
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    for run in runs {
        let out = run.wait_with_output().unwrap();
        assert!(out.status.success(), "{}", stderr(&out));
    }
    // Whichever run swapped in last, its files agree with each other.
    let rel = tmp.join("rel");
    let sidecar: serde_json::Value =
        serde_json::from_slice(&std::fs::read(rel.join("relief.json")).unwrap()).unwrap();
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(rel.join("report.json")).unwrap()).unwrap();
    let resolution = report["options"]["resolution"].as_u64().unwrap();
    assert_eq!(sidecar["options"]["resolution"].as_u64(), Some(resolution));
    let png = hollowface::io::image::decode_grey(&std::fs::read(rel.join("height.png")).unwrap()).unwrap();
    assert_eq!(png.width.max(png.height) as u64, resolution);
    assert_eq!(debris(tmp.path()), Vec::<String>::new());
}
