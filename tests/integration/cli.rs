//! The command, run as a user would, in fresh temporary folders.

use super::util::{TempDir, hollowface, shared_data};
use hollowface::io::image::decode_grey;
use hollowface::io::obj::{load_obj, load_obj_positions};
use hollowface::io::relief_dir::load_relief;
use hollowface::mesh::{Animation, Pose};
use hollowface::relief::{ReliefOptions, make_relief};
use hollowface::solver::PoissonSolver;
use std::path::Path;

const OUTPUTS: [&str; 9] = [
    "heat_lambda.png",
    "heat_w.png",
    "height.png",
    "mask.png",
    "relief.json",
    "relief.obj",
    "report.json",
    "weight.png",
    "weights.txt",
];

/// Checks an output folder: every file, a report that parses, PNGs of the reported size.
fn check_outputs(dir: &Path) -> serde_json::Value {
    for name in OUTPUTS {
        assert!(dir.join(name).is_file(), "missing {name}");
    }
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("report.json")).unwrap()).unwrap();
    let (w, h) = (report["raster"]["width"].as_u64().unwrap(), report["raster"]["height"].as_u64().unwrap());
    let png = decode_grey(&std::fs::read(dir.join("height.png")).unwrap()).unwrap();
    assert_eq!((png.width as u64, png.height as u64, png.bit_depth), (w, h, 16));
    assert!(report["relief"]["solver"]["relative_residual"].as_f64().unwrap() <= 1e-8);
    report
}

/// The reloaded relief matches one computed in memory to 1/65535 of the depth range.
fn check_reload(dir: &Path, animation: &Animation, weights: &[f64], resolution: usize) {
    let options = hollowface::heightfield::RasterOptions::default().with_resolution(resolution);
    let (field, _, _) = hollowface::heightfield::rasterize(animation.rest(), weights, &options).unwrap();
    let (relief, _) = make_relief(&field, &ReliefOptions::default(), &mut PoissonSolver::new()).unwrap();
    let (loaded, sidecar) = load_relief(dir).unwrap();
    assert_eq!(sidecar.grid, relief.field.grid);
    assert_eq!(loaded.field.mask, relief.field.mask);
    let (lo, hi) = relief.field.height_range();
    let max =
        loaded.field.height.iter().zip(&relief.field.height).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    // The solves differ only by rounding; quantisation is at most half a step.
    assert!(max <= (hi - lo) / 65535.0, "reload error {max} for range {}", hi - lo);
}

#[test]
fn demo_runs_end_to_end() {
    let tmp = TempDir::new("demo");
    let out = hollowface(tmp.path(), &["demo", "-q", "--resolution", "256"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.stderr.is_empty(), "quiet prints nothing: {}", String::from_utf8_lossy(&out.stderr));
    let dir = tmp.join("hollowface-demo");
    let report = check_outputs(&dir);
    assert_eq!(report["command"], "demo");
    // The preview folder holds what the preview command writes: its report (with the viewing guide, at the
    // demo print's 100 mm) and the viewer page.
    let preview: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("preview").join("preview.json")).unwrap()).unwrap();
    assert_eq!(preview["preview"]["guide"]["input"]["height_mm"].as_f64().unwrap().round(), 100.0);
    assert_eq!(preview["frames"], report["preview"]["frames"]);
    assert!(dir.join("preview").join("viewer.html").is_file());
    let animation = hollowface::demo::bunny_animation().unwrap();
    let text = std::fs::read_to_string(dir.join("weights.txt")).unwrap();
    let weights = hollowface::io::weights::decode_weights(&text, "weights.txt").unwrap();
    check_reload(&dir, &animation, &weights, 256);
}

#[test]
fn relief_on_the_bunny_fixture() {
    let Some(data) = shared_data("relief_on_the_bunny_fixture") else { return };
    let bunny = data.join("bunny");
    let tmp = TempDir::new("fixture");
    let arg = |n: &str| bunny.join(n).display().to_string();
    let (mesh_arg, p1, p2, p3) =
        (arg("bunny.obj"), arg("head_turn_1.obj"), arg("head_turn_2.obj"), arg("head_turn_3.obj"));
    let out = hollowface(
        tmp.path(),
        &[
            "relief",
            "--mesh",
            &mesh_arg,
            "--pose",
            &p1,
            "--pose",
            &p2,
            "--pose",
            &p3,
            "--resolution",
            "200",
            "-o",
            "out",
            "--json",
        ],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let printed: serde_json::Value = serde_json::from_slice(&out.stdout).expect("--json prints the report");
    let dir = tmp.join("out");
    let report = check_outputs(&dir);
    assert_eq!(printed, report);
    let angles: Vec<f64> = report["weights"]["poses"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["angle_degrees"].as_f64().unwrap())
        .collect();
    for (a, b) in angles.iter().zip([10.0, 20.0, 30.0]) {
        assert!((a - b).abs() < 1.0, "{a} vs {b}");
    }
    // Reusing the written weights skips the solve and gives the same relief.
    let (rest, _) = load_obj(&bunny.join("bunny.obj")).unwrap();
    let text = std::fs::read_to_string(dir.join("weights.txt")).unwrap();
    let weights = hollowface::io::weights::decode_weights(&text, "weights.txt").unwrap();
    let poses = vec![Pose { name: p1.clone(), positions: load_obj_positions(Path::new(&p1)).unwrap() }];
    check_reload(&dir, &Animation::new(rest, poses).unwrap(), &weights, 200);
    let weights_arg = dir.join("weights.txt").display().to_string();
    let again = hollowface(
        tmp.path(),
        &[
            "relief",
            "--mesh",
            &mesh_arg,
            "--weights",
            &weights_arg,
            "--resolution",
            "200",
            "-o",
            "again",
            "-q",
        ],
    );
    assert!(again.status.success(), "{}", String::from_utf8_lossy(&again.stderr));
    let (a, _) = load_relief(&dir).unwrap();
    let (b, _) = load_relief(&tmp.join("again")).unwrap();
    let (lo, hi) = a.field.height_range();
    let max = a.field.height.iter().zip(&b.field.height).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    // weights.txt keeps 6 decimals, so the reliefs agree to a few quantisation steps.
    assert!(max <= 1e-3 * (hi - lo), "the same weights give the same relief: {max}");
}

/// Runs a command that must fail on bad input: exit code 1, one clear message naming `needle`, no panic,
/// and no output left behind.
fn check_bad(tmp: &TempDir, args: &[&str], needle: &str) {
    let before = tmp.files();
    let out = hollowface(tmp.path(), args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
    assert!(stderr.contains(needle), "{args:?}: `{stderr}` does not mention `{needle}`");
    let errors = stderr.lines().filter(|l| l.starts_with("error: ")).count();
    assert_eq!(errors, 1, "one error message: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(tmp.files(), before, "{args:?} left files behind");
}

#[test]
fn bad_input_is_reported_clearly() {
    let tmp = TempDir::new("bad");
    let write = |name: &str, text: &[u8]| std::fs::write(tmp.join(name), text).unwrap();
    write("tri.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 1\nf 1 2 3\nf 2 4 3\n");
    write("tri_moved.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 2\n");
    write("three.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    write("nan.obj", b"v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n");
    write("range.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
    write("empty.obj", b"");
    write("picture.obj", b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR");
    write("w.txt", b"0\n0.5\nfoo\n");
    write("w4.txt", b"0\n0\n0\n1\n");
    write("a_file", b"x");
    fn relief(mesh: &str) -> Vec<&str> {
        vec!["relief", "--mesh", mesh, "--pose", "three.obj", "-o", "out"]
    }
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (relief("missing.obj"), "missing.obj"),
        (relief("picture.obj"), "picture.obj: not a Wavefront OBJ"),
        (relief("nan.obj"), "nan.obj: line 2: vertex 2 has a non-finite coordinate"),
        (relief("range.obj"), "range.obj: line 4: a face refers to vertex 9"),
        (relief("empty.obj"), "empty.obj"),
        (relief("tri.obj"), "three.obj: the pose has 3 vertices but the rest mesh has 4"),
        (vec!["relief", "--mesh", "tri.obj", "-o", "out"], "no poses and no weights"),
        (vec!["relief", "--mesh", "tri.obj", "--weights", "w.txt", "-o", "out"], "w.txt: line 3"),
        (vec!["relief", "--mesh", "tri.obj", "--pose", "tri.obj", "-o", "out"], "nothing moves"),
        (vec!["relief", "--mesh", "tri.obj", "--weights", "missing.txt", "-o", "out"], "missing.txt"),
        (
            vec![
                "relief",
                "--mesh",
                "tri.obj",
                "--weights",
                "w4.txt",
                "--pose",
                "tri_moved.obj",
                "-o",
                "out",
            ],
            "add --poses-for-preview",
        ),
        (
            vec!["relief", "--mesh", "tri.obj", "--pose", "tri_moved.obj", "--max-parts", "0", "-o", "out"],
            "the most moving parts must be at least 1",
        ),
        (
            vec!["relief", "--mesh", "tri.obj", "--resolution", "1", "--pose", "tri_moved.obj", "-o", "out"],
            "resolution 1",
        ),
        (
            vec!["relief", "--mesh", "tri.obj", "--fill-gaps", "2", "--pose", "tri_moved.obj", "-o", "out"],
            "--fill-gaps 2 must be a fraction",
        ),
        (vec!["relief", "--mesh", "three.obj", "--weights", "w.txt", "--bogus", "-o", "out"], "--bogus"),
        (vec!["demo", "-o", "a_file/out"], "a_file"),
        (vec!["demo", "-o", "a_file"], "a_file"),
    ];
    for (args, needle) in &cases {
        check_bad(&tmp, args, needle);
    }
}

#[test]
fn unwritable_output_folder() {
    let tmp = TempDir::new("ro");
    if is_root() {
        // Root ignores permissions; /proc cannot be written by anyone.
        check_bad(
            &tmp,
            &["demo", "--resolution", "64", "-o", "/proc/hollowface-out"],
            "/proc/hollowface-out",
        );
    } else {
        std::fs::create_dir(tmp.join("ro")).unwrap();
        let mut perms = std::fs::metadata(tmp.join("ro")).unwrap().permissions();
        std::os::unix::fs::PermissionsExt::set_mode(&mut perms, 0o555);
        std::fs::set_permissions(tmp.join("ro"), perms).unwrap();
        check_bad(&tmp, &["demo", "--resolution", "64", "-o", "ro/out"], "ro/out");
    }
}

fn is_root() -> bool {
    std::fs::read_to_string("/proc/self/status")
        .map(|s| s.lines().any(|l| l.starts_with("Uid:") && l.split_whitespace().nth(1) == Some("0")))
        .unwrap_or(false)
}

#[test]
fn help_shows_an_example() {
    let tmp = TempDir::new("help");
    for command in ["relief", "demo"] {
        let out = hollowface(tmp.path(), &[command, "--help"]);
        assert!(out.status.success());
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains("Example:") && text.contains(&format!("hollowface {command}")), "{text}");
    }
}
