//! Inputs that lie, block, never end or are merely odd (issue 16): each fails within seconds and small
//! memory with one message naming the file and the problem, or, for a texture or material library, loads
//! without it and says why. The files are in `tests/data/bad/` (see its README); the large ones are made here.

use super::util::TempDir;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn bad(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests").join("data").join("bad").join(name)
}

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests").join("data").join(name)
}

/// The address-space limit the lying inputs run under: the decoders must not try their claimed gigabytes.
const ADDRESS_SPACE_KIB: u64 = 2 << 20;

/// Runs the binary in `dir` under a 2 GiB address-space limit (`ulimit -v`), killed after `seconds`.
fn run_limited(dir: &Path, args: &[&str], seconds: u64) -> (Output, Duration) {
    let bin = env!("CARGO_BIN_EXE_hollowface");
    let script = format!("ulimit -v {ADDRESS_SPACE_KIB} && exec \"$0\" \"$@\"");
    let started = Instant::now();
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(script)
        .arg(bin)
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = started + Duration::from_secs(seconds);
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > deadline {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!("{args:?} still ran after {seconds} s: {}", String::from_utf8_lossy(&out.stderr));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    (child.wait_with_output().unwrap(), started.elapsed())
}

/// The command fails as bad input: exit code 1, one error naming every needle, no panic.
fn check_fails(dir: &Path, args: &[&str], needles: &[&str]) {
    let (out, took) = run_limited(dir, args, 60);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{args:?} ({took:?}): {stderr}");
    assert!(!stderr.contains("panicked") && !stderr.contains("memory allocation"), "{stderr}");
    assert_eq!(stderr.lines().filter(|l| l.starts_with("error: ")).count(), 1, "{stderr}");
    for needle in needles {
        assert!(stderr.contains(needle), "{args:?}: `{stderr}` does not mention `{needle}`");
    }
}

/// The command succeeds; returns its standard error.
fn check_succeeds(dir: &Path, args: &[&str]) -> String {
    let (out, took) = run_limited(dir, args, 60);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{args:?} ({took:?}): {stderr}");
    stderr
}

/// A small relief folder (8 × 6 cells, a bump in the middle), written with the library's encoder.
fn write_relief(dir: &Path) {
    use hollowface::heightfield::{Grid, HeightField};
    use hollowface::relief::{Relief, ReliefMode, lambda_field};
    let grid = Grid { width: 8, height: 6, cell_size: 1.0, origin_x: 0.0, origin_y: 6.0 };
    let n = grid.width * grid.height;
    let mask: Vec<bool> = (0..n).map(|k| (1..7).contains(&(k % 8)) && (1..5).contains(&(k / 8))).collect();
    let height = (0..n).map(|k| if mask[k] { 1.0 + (k % 3) as f64 } else { 0.0 }).collect();
    let weight = mask.iter().map(|&m| if m { 0.5 } else { 0.0 }).collect();
    let field = HeightField { grid, height, mask, weight, albedo: None };
    let lambda = lambda_field(&field, ReliefMode::Object);
    let relief = Relief { field, lambda, mode: ReliefMode::Object };
    let files = hollowface::io::relief_dir::encode_relief(
        &relief,
        "source",
        serde_json::json!({}),
        serde_json::json!({}),
    )
    .unwrap();
    std::fs::create_dir_all(dir).unwrap();
    for (name, bytes) in files {
        std::fs::write(dir.join(name), bytes).unwrap();
    }
}

/// Edits a relief folder's sidecar.
fn edit_sidecar(dir: &Path, edit: impl FnOnce(&mut serde_json::Value)) {
    let path = dir.join("relief.json");
    let mut json: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    edit(&mut json);
    std::fs::write(&path, serde_json::to_vec(&json).unwrap()).unwrap();
}

/// An OBJ quad textured by `texture` through `m.mtl`, written into `dir`.
fn write_textured_quad(dir: &Path, obj: &str, texture: &str) {
    let text = std::fs::read_to_string(data("quad_textured.obj")).unwrap();
    let text: String = text
        .lines()
        .map(|l| if l.starts_with("mtllib") { "mtllib m.mtl" } else { l })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(dir.join(obj), text + "\n").unwrap();
    std::fs::write(dir.join("m.mtl"), format!("newmtl checker\nKd 1 1 1\nmap_Kd {texture}\n")).unwrap();
}

#[test]
fn a_lying_png_fails_quickly_in_every_role() {
    let tmp = TempDir::new("lying");
    let lying = bad("lying_grey16.png");
    let lying_rgba = bad("lying_rgba16.png");
    let claim = ["65535 × 65535", "HOLLOWFACE_MAX_PIXELS"];
    // A height map to print.
    let arg = lying.display().to_string();
    check_fails(
        tmp.path(),
        &["print", &arg, "-o", "x.stl", "--profile", "prusa-mk4"],
        &[&arg, claim[0], claim[1]],
    );
    // Each picture of a relief folder, printed and previewed.
    for name in ["height.png", "mask.png", "weight.png"] {
        let rel = tmp.join(&format!("rel-{name}"));
        write_relief(&rel);
        std::fs::copy(&lying, rel.join(name)).unwrap();
        let rel = rel.display().to_string();
        check_fails(tmp.path(), &["print", &rel, "-o", "x.stl", "--profile", "prusa-mk4"], &[name, claim[0]]);
        check_fails(tmp.path(), &["preview", &rel, "-o", "pv"], &[name, claim[1]]);
    }
    // A portrait's picture (read before anything else it needs).
    let arg = lying_rgba.display().to_string();
    let portrait =
        ["portrait", &arg, "--landmarks", "x.pts", "--face-space", "f.bin", "--landmark-map", "m.txt"];
    check_fails(tmp.path(), &[&portrait[..], &["-o", "out"]].concat(), &[&arg, claim[0]]);
    // A texture only warns: the mesh loads without it.
    std::fs::copy(&lying_rgba, tmp.join("lying.png")).unwrap();
    write_textured_quad(tmp.path(), "quad.obj", "lying.png");
    let stderr =
        check_succeeds(tmp.path(), &["preview", "quad.obj", "-o", "pv", "--size", "64", "--angles", "0"]);
    assert!(
        stderr.contains("warning") && stderr.contains("lying.png") && stderr.contains(claim[0]),
        "{stderr}"
    );
}

#[test]
fn the_pixel_limit_is_raised_by_its_variable() {
    let png = std::fs::read(data("checker.png")).unwrap();
    let limits = hollowface::io::image::ImageLimits::with_pixels(3);
    let err = hollowface::io::image::decode_picture_with(&png, &limits).unwrap_err().to_string();
    assert!(err.contains("more than hollowface decodes (3 pixels"), "{err}");
    let tmp = TempDir::new("limit-var");
    let grey = hollowface::io::image::encode_grey16(4, 4, &[30000; 16]).unwrap();
    std::fs::write(tmp.join("h.png"), grey).unwrap();
    let run = |value: &str| {
        Command::new(env!("CARGO_BIN_EXE_hollowface"))
            .current_dir(tmp.path())
            .env("HOLLOWFACE_MAX_PIXELS", value)
            .args(["print", "h.png", "-o", "x.stl", "--profile", "prusa-mk4"])
            .output()
            .unwrap()
    };
    let out = run("3");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.code() == Some(1) && stderr.contains("HOLLOWFACE_MAX_PIXELS"), "{stderr}");
    let out = run("lots");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.code() == Some(1) && stderr.contains("`lots` is not a pixel count"), "{stderr}");
    let out = run("1000000");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn truncated_images_are_errors_or_warnings() {
    let tmp = TempDir::new("truncated");
    let png = bad("truncated.png").display().to_string();
    check_fails(
        tmp.path(),
        &["print", &png, "-o", "x.stl", "--profile", "prusa-mk4"],
        &[&png, "not a readable PNG"],
    );
    let whole = std::fs::read(data("small.jpg")).unwrap();
    let image = hollowface::io::image::decode_picture(&whole).unwrap();
    assert_eq!((image.width, image.height), (16, 16));
    let cut = std::fs::read(bad("truncated.jpg")).unwrap();
    let err = hollowface::io::image::decode_picture(&cut).unwrap_err().to_string();
    assert!(err.contains("truncated"), "{err}");
    // Every cut of the JPEG is an error, never a picture with grey rows.
    for at in (2..whole.len() - 2).step_by(7) {
        assert!(hollowface::io::image::decode_picture(&whole[..at]).is_err(), "cut at {at} decoded");
    }
    std::fs::copy(bad("truncated.jpg"), tmp.join("cut.jpg")).unwrap();
    write_textured_quad(tmp.path(), "quad.obj", "cut.jpg");
    let (mesh, warnings) = hollowface::io::obj::load_obj(&tmp.join("quad.obj")).unwrap();
    assert!(!mesh.has_texture());
    assert!(
        warnings.iter().any(|w| w.message.contains("cut.jpg") && w.message.contains("truncated")),
        "{warnings:?}"
    );
}

/// Makes a FIFO with `mkfifo`, or says why the test skips.
fn mkfifo(path: &Path) -> bool {
    let made = Command::new("mkfifo").arg(path).status().is_ok_and(|s| s.success());
    if !made {
        eprintln!("skipping the FIFO cases: mkfifo is not available");
    }
    made
}

#[test]
fn fifos_devices_and_folders_are_refused_within_seconds() {
    let tmp = TempDir::new("fifo");
    std::fs::write(tmp.join("tri.obj"), b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    std::fs::create_dir(tmp.join("folder.obj")).unwrap();
    std::os::unix::fs::symlink("/dev/zero", tmp.join("zero.stl")).unwrap();
    fn relief<'a>(mesh: &'a str, pose: &'a str) -> Vec<&'a str> {
        vec!["relief", "--mesh", mesh, "--pose", pose, "-o", "out"]
    }
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (relief("/dev/zero", "tri.obj"), vec!["/dev/zero", "character device"]),
        (relief("tri.obj", "/dev/zero"), vec!["/dev/zero", "not a regular file"]),
        (relief("folder.obj", "tri.obj"), vec!["folder.obj", "it is a folder"]),
        (
            vec!["print", "/dev/zero", "-o", "x.stl", "--profile", "prusa-mk4"],
            vec!["/dev/zero", "character device"],
        ),
        (vec!["preview", "/dev/zero", "-o", "pv"], vec!["/dev/zero", "character device"]),
        (vec!["papercraft", "zero.stl", "-o", "pc"], vec!["zero.stl", "character device"]),
        (vec!["profiles", "--check", "/dev/zero"], vec!["/dev/zero", "character device"]),
    ];
    for (args, needles) in &cases {
        check_fails(tmp.path(), args, needles);
    }
    // A relief whose sidecar names a device as its height map.
    write_relief(&tmp.join("rel"));
    edit_sidecar(&tmp.join("rel"), |j| j["height"]["file"] = "/dev/zero".into());
    check_fails(
        tmp.path(),
        &["print", "rel", "-o", "x.stl", "--profile", "prusa-mk4"],
        &["/dev/zero", "device"],
    );
    if !mkfifo(&tmp.join("fifo")) {
        return;
    }
    for args in [vec!["print", "fifo", "-o", "x.stl", "--profile", "prusa-mk4"], relief("fifo", "tri.obj")] {
        check_fails(tmp.path(), &args, &["fifo", "FIFO"]);
    }
    // A FIFO as a material library only warns; as a relief's source mesh, the contact sheet does without it.
    std::fs::write(tmp.join("m.obj"), b"mtllib fifo\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n")
        .unwrap();
    let stderr =
        check_succeeds(tmp.path(), &["preview", "m.obj", "-o", "pv", "--size", "32", "--angles", "0"]);
    assert!(stderr.contains("material library not read") && stderr.contains("FIFO"), "{stderr}");
    edit_sidecar(&tmp.join("rel"), |j| {
        j["height"]["file"] = "height.png".into();
        j["source"] = serde_json::json!({ "mesh": tmp.join("fifo").display().to_string(), "poses": [] });
    });
    let stderr =
        check_succeeds(tmp.path(), &["preview", "rel", "-o", "pv2", "--size", "32", "--angles", "0"]);
    assert!(stderr.contains("FIFO"), "{stderr}");
}

#[test]
fn messages_name_the_file_and_the_problem_once() {
    let tmp = TempDir::new("messages");
    let flat = bad("flat.obj").display().to_string();
    let (out, _) = run_limited(tmp.path(), &["preview", &flat, "-o", "pv"], 60);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert_eq!(stderr.matches("have zero area").count(), 1, "said twice: {stderr}");
    let huge = bad("huge_tetra.obj").display().to_string();
    check_fails(
        tmp.path(),
        &["preview", &huge, "-o", "pv"],
        &[&huge, "line 3", "1e200", "scale the mesh down"],
    );
    let hfs = bad("facespace_bad_first_line.hfs").display().to_string();
    check_fails(tmp.path(), &["face-space", &hfs], &[&hfs, "hollowface format", "line 1"]);
    let (out, _) = run_limited(tmp.path(), &["face-space", &hfs], 60);
    assert!(!String::from_utf8_lossy(&out.stderr).contains("class version"));
    let map = std::fs::read_to_string(bad("landmark_map_empty.txt")).unwrap();
    let err = hollowface::face::align::parse_landmark_map(&map).unwrap_err().to_string();
    assert!(err.contains("no [landmark_mappings]") && !err.contains("line 0"), "{err}");
    // A sidecar whose scale makes the heights overflow names the key.
    write_relief(&tmp.join("rel"));
    edit_sidecar(&tmp.join("rel"), |j| j["height"]["scale"] = 1e308.into());
    for command in
        [&["print", "rel", "-o", "x.stl", "--profile", "prusa-mk4"][..], &["preview", "rel", "-o", "pv"]]
    {
        check_fails(tmp.path(), command, &["relief.json", "`height.scale`", "1e308"]);
    }
    // A Latin-1 comment and object name are not binary data.
    let (mesh, warnings) = hollowface::io::obj::load_obj(&bad("latin1_comment.obj")).unwrap();
    assert_eq!((mesh.vertex_count(), mesh.triangle_count()), (4, 4));
    assert!(warnings.is_empty(), "{warnings:?}");
    // A material colour with one number: a warning naming the library's line, not a panic.
    let (_, warnings) = hollowface::io::obj::load_obj(&bad("short_kd.obj")).unwrap();
    assert!(warnings.iter().any(|w| w.message.contains("short_kd.mtl: line 3: `Kd`")), "{warnings:?}");
    let binary = tmp.join("binary.obj");
    std::fs::write(&binary, b"v 0 0 0\nv 1 0 \xff\xfe\n").unwrap();
    let err = hollowface::io::obj::load_obj(&binary).unwrap_err().to_string();
    assert!(err.contains("line 2") && err.contains("not UTF-8"), "{err}");
}

#[test]
fn closed_standard_streams_end_quietly() {
    let tmp = TempDir::new("closed");
    for (args, closed_stdout) in
        [(vec!["demo", "--resolution", "32", "-o", "d"], false), (vec!["profiles"], true)]
    {
        let mut command = Command::new(env!("CARGO_BIN_EXE_hollowface"));
        command.current_dir(tmp.path()).args(&args).stdin(Stdio::null());
        if closed_stdout {
            command.stdout(Stdio::piped()).stderr(Stdio::null());
        } else {
            command.stdout(Stdio::null()).stderr(Stdio::piped());
        }
        let mut child = command.spawn().unwrap();
        // Close our end of the pipe at once: every write of the command then fails (EPIPE).
        drop(child.stdout.take());
        drop(child.stderr.take());
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(0), "{args:?} with a closed stream: {status:?}");
    }
}

/// The corners of a polygon of `n` corners on the unit circle, or of a 9-gon walked round `n / 9` times.
fn polygon_obj(n: usize, lapped: bool) -> String {
    let sides = if lapped { 9 } else { n };
    let mut text = String::with_capacity(40 * sides + 8 * n);
    for k in 0..sides {
        let a = std::f64::consts::TAU * k as f64 / sides as f64;
        text.push_str(&format!("v {:.9} {:.9} 0\n", a.cos(), a.sin()));
    }
    text.push('f');
    for k in 0..n {
        text.push_str(&format!(" {}", 1 + k % sides));
    }
    text.push('\n');
    text
}

#[test]
fn polygons_with_many_corners_load_and_render_in_linear_time() {
    let tmp = TempDir::new("polygon");
    let n = 65_536;
    let none = |_: &str| -> std::io::Result<Vec<u8>> { Err(std::io::ErrorKind::NotFound.into()) };
    // A convex polygon: n - 2 triangles without slivers (their bounding boxes add up to a few times the
    // polygon's, where a fan's add up to about n / 3 times).
    let (mesh, _) =
        hollowface::io::obj::decode_obj(polygon_obj(n, false).as_bytes(), "disc.obj", &none).unwrap();
    assert_eq!(mesh.triangle_count(), n - 2);
    assert_eq!(mesh.degenerate_count(), 0);
    let p = mesh.positions();
    let boxes: f64 = mesh
        .triangles()
        .iter()
        .map(|t| {
            let xs = t.map(|i| p[i as usize].x);
            let ys = t.map(|i| p[i as usize].y);
            let span = |v: [f64; 3]| {
                v.iter().copied().fold(f64::MIN, f64::max) - v.iter().copied().fold(f64::MAX, f64::min)
            };
            span(xs) * span(ys)
        })
        .sum();
    assert!(boxes < 4.0 * 4.0, "the triangles' boxes add up to {boxes}, the polygon's box is 4");
    // Both render in seconds (before: more than 100 s each).
    std::fs::write(tmp.join("disc.obj"), polygon_obj(n, false)).unwrap();
    std::fs::write(tmp.join("lapped.obj"), polygon_obj(n, true)).unwrap();
    let started = Instant::now();
    check_succeeds(tmp.path(), &["preview", "disc.obj", "-o", "pv1", "--angles", "0", "--size", "256"]);
    let stderr =
        check_succeeds(tmp.path(), &["preview", "lapped.obj", "-o", "pv2", "--angles", "0", "--size", "256"]);
    assert!(stderr.contains("line 10") && stderr.contains("visits a vertex more than once"), "{stderr}");
    assert!(started.elapsed() < Duration::from_secs(30), "took {:?}", started.elapsed());
    let (mesh, warnings) =
        hollowface::io::obj::decode_obj(polygon_obj(n, true).as_bytes(), "lapped.obj", &none).unwrap();
    assert!(mesh.triangle_count() <= 84, "{} triangles from 9 vertices", mesh.triangle_count());
    assert_eq!(warnings.len(), 1, "{warnings:?}");
}
