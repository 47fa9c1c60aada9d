//! Frame sequences (`--pose-sequence`): natural order, the poses chosen by farthest-point sampling, and
//! frames that do not fit the rest mesh; quad meshes split the same way for the rest mesh and its frames.

use super::util::{TempDir, hollowface};
use hollowface::demo::{BUNNY_OBJ, head_turn, head_weight};
use hollowface::math::Vec3;
use serde_json::Value;

/// The head-turn angle of frames `f_1` … `f_12`: farthest-point sampling from the rest pose picks 30°
/// (frame 12), then 13° (frame 7: farthest from 0° and 30°), then 21° (frame 9), with no ties.
const ANGLES: [f64; 12] = [1.0, 2.0, 3.0, 5.0, 8.0, 12.0, 13.0, 18.0, 21.0, 24.0, 27.0, 30.0];

fn obj_positions(positions: &[Vec3]) -> String {
    positions.iter().map(|p| format!("v {} {} {}\n", p.x, p.y, p.z)).collect()
}

/// Writes the bunny as `bunny.obj` and its frames into `frames/`; returns the rest positions.
fn write_frames(tmp: &TempDir) -> Vec<Vec3> {
    std::fs::write(tmp.join("bunny.obj"), BUNNY_OBJ).unwrap();
    let no_files = |_: &str| -> std::io::Result<Vec<u8>> { Err(std::io::ErrorKind::NotFound.into()) };
    let (mesh, _) = hollowface::io::obj::decode_obj(BUNNY_OBJ, "bunny.obj", &no_files).unwrap();
    let weights: Vec<f64> = mesh.positions().iter().map(head_weight).collect();
    std::fs::create_dir_all(tmp.join("frames")).unwrap();
    for (k, &a) in ANGLES.iter().enumerate() {
        let pose = head_turn(mesh.positions(), &weights, a);
        std::fs::write(tmp.join(&format!("frames/f_{}.obj", k + 1)), obj_positions(&pose)).unwrap();
    }
    mesh.positions().to_vec()
}

#[test]
fn a_sequence_picks_the_frames_that_cover_the_motion() {
    let tmp = TempDir::new("sequence-pick");
    write_frames(&tmp);
    for pattern in ["frames/f_*.obj", "frames"] {
        let out_dir = format!("out-{}", pattern.len());
        let args = [
            "relief",
            "--mesh",
            "bunny.obj",
            "--pose-sequence",
            pattern,
            "--poses",
            "3",
            "--resolution",
            "96",
            "-o",
            &out_dir,
        ];
        let out = hollowface(tmp.path(), &args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let stdout = String::from_utf8_lossy(&out.stderr);
        assert!(stdout.contains("frames 6, 8, 11 (f_7.obj, f_9.obj, f_12.obj)"), "{stdout}");
        let report: Value =
            serde_json::from_slice(&std::fs::read(tmp.join(&out_dir).join("report.json")).unwrap()).unwrap();
        let clip = &report["inputs"]["clip"];
        assert_eq!(clip["frames"], serde_json::json!([6, 8, 11]), "{clip}");
        assert_eq!(clip["frame_count"], 12);
        let angles: Vec<f64> = report["weights"]["poses"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["angle_degrees"].as_f64().unwrap())
            .collect();
        for (got, want) in angles.iter().zip([13.0, 21.0, 30.0]) {
            assert!((got - want).abs() < 0.1, "angles {angles:?}");
        }
    }
}

#[test]
fn a_frame_with_another_vertex_count_is_named() {
    let tmp = TempDir::new("sequence-bad");
    let rest = write_frames(&tmp);
    std::fs::write(tmp.join("frames/f_5.obj"), obj_positions(&rest[..rest.len() - 1])).unwrap();
    let args = ["relief", "--mesh", "bunny.obj", "--pose-sequence", "frames/f_*.obj", "-o", "out"];
    let out = hollowface(tmp.path(), &args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("f_5.obj") && err.contains(&format!("{} vertices", rest.len() - 1)), "{err}");
    assert!(!tmp.join("out").exists());
    let out = hollowface(
        tmp.path(),
        &["relief", "--mesh", "bunny.obj", "--pose-sequence", "frames/g_*.obj", "-o", "out"],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("no file") && err.contains("g_*.obj"), "{err}");
}

/// A 3 × 3 grid of quads bent along x, its frames the right column lifted: the frames share the rest
/// mesh's vertex order, and each quad is split once, so the rest mesh and every pose have one triangulation.
#[test]
fn quad_meshes_and_their_frames() {
    let tmp = TempDir::new("sequence-quads");
    let vertex = |i: usize, j: usize, lift: f64| {
        let x = i as f64;
        Vec3::new(x, j as f64, 0.3 * (x - 1.5).powi(2) + if i == 3 { lift } else { 0.0 })
    };
    let grid = |lift: f64| (0..16).map(|k| vertex(k % 4, k / 4, lift)).collect::<Vec<_>>();
    let mut text = obj_positions(&grid(0.0));
    for j in 0..3 {
        for i in 0..3 {
            let k = j * 4 + i + 1;
            text.push_str(&format!("f {} {} {} {}\n", k, k + 1, k + 5, k + 4));
        }
    }
    std::fs::write(tmp.join("quads.obj"), text).unwrap();
    std::fs::create_dir_all(tmp.join("q")).unwrap();
    for k in 1..=4 {
        std::fs::write(tmp.join(&format!("q/frame{k}.obj")), obj_positions(&grid(0.1 * k as f64))).unwrap();
    }
    let out = hollowface(
        tmp.path(),
        &[
            "relief",
            "--mesh",
            "quads.obj",
            "--pose-sequence",
            "q",
            "--poses",
            "2",
            "--resolution",
            "32",
            "-o",
            "out",
        ],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: Value = serde_json::from_slice(&std::fs::read(tmp.join("out/report.json")).unwrap()).unwrap();
    assert_eq!(report["mesh"]["triangle_count"], 18);
    assert_eq!(report["inputs"]["clip"]["files"], serde_json::json!(["frame2.obj", "frame4.obj"]));
}
