//! glTF 2.0 input: files written here with known morph targets, skins and clips, evaluated against
//! hand-computed positions, and `hollowface relief --mesh x.glb` end to end.

use super::gltf_writer::GltfWriter;
use super::util::{TempDir, hollowface};
use hollowface::demo::{BUNNY_OBJ, PIVOT, head_weight};
use hollowface::io::gltf::{GltfScene, decode_gltf};
use hollowface::math::Vec3;
use serde_json::{Value, json};

fn no_files(_: &str) -> std::io::Result<Vec<u8>> {
    Err(std::io::ErrorKind::NotFound.into())
}

fn decode(bytes: &[u8]) -> GltfScene {
    decode_gltf(bytes, "t.glb", &no_files).unwrap_or_else(|e| panic!("{e}")).0
}

fn close(a: Vec3, b: [f64; 3], what: &str) {
    let b = Vec3::from(b);
    assert!((a - b).norm() < 1e-6, "{what}: {a:?} != {b:?}");
}

/// A quaternion (x, y, z, w) of `degrees` about an axis.
fn quat(axis: [f32; 3], degrees: f32) -> [f32; 4] {
    let (s, c) = (degrees.to_radians() / 2.0).sin_cos();
    [axis[0] * s, axis[1] * s, axis[2] * s, c]
}

/// One triangle (0,0,0), (1,0,0), (0,1,0) with two morph targets (vertex 0 up by 1 in z, vertex 1 by 2),
/// and one clip per interpolation mode on its weights, plus rotation clips of its node.
fn morph_triangle() -> Vec<u8> {
    let mut w = GltfWriter::default();
    let pos = w.floats(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0], "VEC3");
    let t0 = w.floats(&[0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], "VEC3");
    let t1 = w.floats(&[0.0, 0.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0], "VEC3");
    let mut sampler = |times: &[f32], values: &[f32], kind: &str, interpolation: &str| {
        let input = w.floats(times, "SCALAR");
        let output = w.floats(values, kind);
        json!({ "input": input, "output": output, "interpolation": interpolation })
    };
    let weights = |s: Value| json!({ "samplers": [s], "channels": [{ "sampler": 0, "target": { "node": 0, "path": "weights" } }] });
    let rotation = |s: Value| json!({ "samplers": [s], "channels": [{ "sampler": 0, "target": { "node": 0, "path": "rotation" } }] });
    let mut animations = vec![
        weights(sampler(&[0.0, 1.0], &[0.2, 0.4, 0.6, 0.8], "SCALAR", "STEP")),
        weights(sampler(&[0.0, 1.0], &[0.0, 0.0, 1.0, 0.5], "SCALAR", "LINEAR")),
        // Per key: in-tangents, values, out-tangents (2 targets each).
        weights(sampler(
            &[0.0, 2.0],
            &[0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0],
            "SCALAR",
            "CUBICSPLINE",
        )),
    ];
    // 0° to 90° about z, the second key given with its sign flipped (the same rotation).
    let q90 = quat([0.0, 0.0, 1.0], 90.0).map(|x| -x);
    let q0 = quat([0.0, 0.0, 1.0], 0.0);
    animations.push(rotation(sampler(&[0.0, 1.0], &[q0, q90].concat(), "VEC4", "LINEAR")));
    // A cubic spline interpolates the components as they are (no shorter-arc flip): the unflipped key.
    let (zero, q90_cubic) = ([0.0; 4], quat([0.0, 0.0, 1.0], 90.0));
    animations.push(rotation(sampler(
        &[0.0, 1.0],
        &[zero, q0, zero, zero, q90_cubic, zero].concat(),
        "VEC4",
        "CUBICSPLINE",
    )));
    animations.push(rotation(sampler(&[0.0, 1.0], &[q0, q90].concat(), "VEC4", "STEP")));
    let names = ["step", "linear", "cubic", "spin", "spin cubic", "spin step"];
    for (a, name) in animations.iter_mut().zip(names) {
        a["name"] = json!(name);
    }
    let doc = json!({
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0 }],
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": pos }, "targets": [{ "POSITION": t0 }, { "POSITION": t1 }] }], "weights": [0.0, 0.0] }],
        "animations": animations,
    });
    w.glb(doc)
}

fn at(scene: &GltfScene, clip: &str, t: f64) -> Vec<Vec3> {
    scene.rig.evaluate(Some(scene.clip(Some(clip)).unwrap()), t)
}

#[test]
fn morph_weights_in_every_interpolation_mode() {
    let scene = decode(&morph_triangle());
    assert_eq!(scene.rig.clips.len(), 6);
    // Step: the first key's weights (0.2, 0.4) hold until t = 1.
    let p = at(&scene, "step", 0.5);
    close(p[0], [0.0, 0.0, 0.2], "step v0");
    close(p[1], [1.0, 0.0, 0.8], "step v1");
    close(at(&scene, "step", 1.0)[1], [1.0, 0.0, 1.6], "step at the last key");
    // Linear at t = 0.25: weights (0.25, 0.125).
    let p = at(&scene, "linear", 0.25);
    close(p[0], [0.0, 0.0, 0.25], "linear v0");
    close(p[1], [1.0, 0.0, 0.25], "linear v1");
    // Cubic at t = 1 of [0, 2]: s = 1/2, h00 = h01 = 1/2, h10 = 2 × 1/8, h11 = −2 × 1/8;
    // w0 = h10 · 1 + h01 · 1 = 0.75, w1 = h01 · 1 = 0.5.
    let p = at(&scene, "cubic", 1.0);
    close(p[0], [0.0, 0.0, 0.75], "cubic v0");
    close(p[1], [1.0, 0.0, 1.0], "cubic v1");
    // Past the last key, the last value holds; before the first, the first.
    close(at(&scene, "linear", 7.0)[1], [1.0, 0.0, 1.0], "clamped");
    close(at(&scene, "cubic", -1.0)[0], [0.0, 0.0, 0.0], "clamped before");
    // Without the clip: the mesh's default weights (0, 0).
    close(scene.rig.evaluate(None, 0.0)[1], [1.0, 0.0, 0.0], "rest");
}

#[test]
fn rotations_slerp_along_the_shorter_arc() {
    let scene = decode(&morph_triangle());
    let h = std::f64::consts::FRAC_1_SQRT_2;
    close(at(&scene, "spin", 0.5)[1], [h, h, 0.0], "slerp halfway: 45°");
    let third = 30f64.to_radians();
    close(at(&scene, "spin", 1.0 / 3.0)[1], [third.cos(), third.sin(), 0.0], "slerp a third: 30°");
    // Zero tangents: the normalised mean of the two keys halfway, 45° again.
    close(at(&scene, "spin cubic", 0.5)[1], [h, h, 0.0], "cubic halfway");
    close(at(&scene, "spin step", 0.9)[1], [1.0, 0.0, 0.0], "step holds");
    close(at(&scene, "spin step", 1.0)[1], [0.0, 1.0, 0.0], "step at the key");
}

/// A parent node with a matrix (translation by 10 in x), its child scaling by 2 and holding the mesh, and
/// a second instance of the mesh at the root: six vertices, the instances in scene order.
#[test]
fn node_hierarchy_and_instances_are_merged() {
    let mut w = GltfWriter::default();
    let pos = w.floats(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0], "VEC3");
    let matrix = [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 10.0, 0.0, 0.0, 1.0];
    let doc = json!({
        "scenes": [{ "nodes": [0, 2] }],
        "nodes": [{ "matrix": matrix, "children": [1] }, { "scale": [2.0, 2.0, 2.0], "mesh": 0 }, { "mesh": 0, "translation": [0.0, 0.0, -1.0] }],
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": pos } }] }],
    });
    // The same document as a .gltf with its buffer in a data URI reads the same.
    let embedded = decode_gltf(w.gltf_embedded(doc.clone()).as_bytes(), "t.gltf", &no_files).unwrap().0;
    let scene = decode(&w.glb(doc));
    let p = scene.rig.evaluate(None, 0.0);
    assert_eq!(embedded.rig.evaluate(None, 0.0), p);
    assert_eq!(p.len(), 6);
    close(p[1], [12.0, 0.0, 0.0], "scaled and moved");
    close(p[5], [0.0, 1.0, -1.0], "second instance");
    let mesh = scene.mesh(p).unwrap();
    assert_eq!(mesh.triangles(), &[[0, 1, 2], [3, 4, 5]]);
}

/// A 3 × 2 grid of vertices as one strip and as one fan: the same faces as the triangles would give.
#[test]
fn strips_and_fans_become_triangles() {
    for (mode, indices, expected) in [
        (5, vec![0u32, 3, 1, 4, 2, 5], vec![[0, 3, 1], [3, 4, 1], [1, 4, 2], [4, 5, 2]]),
        (6, vec![0u32, 1, 4, 3], vec![[1, 4, 0], [4, 3, 0]]),
    ] {
        let mut w = GltfWriter::default();
        let grid: Vec<f32> = (0..6).flat_map(|k| [(k % 3) as f32, (k / 3) as f32, 0.0]).collect();
        let pos = w.floats(&grid, "VEC3");
        let ind = w.indices(&indices);
        let doc = json!({
            "scenes": [{ "nodes": [0] }], "nodes": [{ "mesh": 0 }],
            "meshes": [{ "primitives": [{ "attributes": { "POSITION": pos }, "indices": ind, "mode": mode }] }],
        });
        let scene = decode(&w.glb(doc));
        let mesh = scene.mesh(scene.rig.evaluate(None, 0.0)).unwrap();
        assert_eq!(mesh.triangles(), &expected[..], "mode {mode}");
    }
}

/// Points and lines are refused (a file of lines only has no mesh).
#[test]
fn lines_are_refused() {
    let mut w = GltfWriter::default();
    let pos = w.floats(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0], "VEC3");
    let doc = json!({
        "scenes": [{ "nodes": [0] }], "nodes": [{ "mesh": 0 }],
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": pos }, "mode": 1 }] }],
    });
    let err = decode_gltf(&w.glb(doc), "lines.glb", &no_files).unwrap_err().to_string();
    assert!(err.contains("lines.glb") && err.contains("no triangle mesh"), "{err}");
}

/// The bunny with a two-joint skin: the root at the origin and the head joint at the demo's neck pivot,
/// each vertex's head weight the demo's smooth weight (of its `f32` position); the clip turns the head
/// 0°, 10°, 20°, 30° about the vertical axis at t = 0, 1, 2, 3 s (linear, so slerp). Returns the file and
/// the head weights.
pub fn skinned_bunny() -> (GltfWriter, Value, Vec<f64>) {
    let (mesh, _) = hollowface::io::obj::decode_obj(BUNNY_OBJ, "bunny.obj", &no_files).unwrap();
    let positions: Vec<f32> =
        mesh.positions().iter().flat_map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect();
    let head: Vec<f64> = positions
        .chunks(3)
        .map(|p| head_weight(&Vec3::new(p[0] as f64, p[1] as f64, p[2] as f64)))
        .map(|w| w as f32 as f64)
        .collect();
    let indices: Vec<u32> = mesh.triangles().iter().flatten().copied().collect();
    let mut w = GltfWriter::default();
    let pos = w.floats(&positions, "VEC3");
    let ind = w.indices(&indices);
    let joints: Vec<u16> = head.iter().flat_map(|_| [0, 1, 0, 0]).collect();
    let joints = w.u16s(&joints, "VEC4");
    let weights: Vec<f32> = head.iter().flat_map(|&h| [1.0 - h as f32, h as f32, 0.0, 0.0]).collect();
    let weights = w.floats(&weights, "VEC4");
    let p = PIVOT.map(|x| x as f32);
    let mut ibm = vec![0.0f32; 32];
    for k in 0..4 {
        ibm[5 * k] = 1.0;
        ibm[16 + 5 * k] = 1.0;
    }
    ibm[16 + 12..16 + 15].copy_from_slice(&[-p[0], -p[1], -p[2]]);
    let ibm = w.floats(&ibm, "MAT4");
    let times = w.floats(&[0.0, 1.0, 2.0, 3.0], "SCALAR");
    let keys: Vec<f32> = [0.0, 10.0, 20.0, 30.0].iter().flat_map(|&a| quat([0.0, 1.0, 0.0], a)).collect();
    let keys = w.floats(&keys, "VEC4");
    let doc = json!({
        "scene": 0,
        "scenes": [{ "nodes": [0, 2] }],
        "nodes": [
            { "name": "root", "children": [1] },
            { "name": "head", "translation": p },
            { "name": "bunny", "mesh": 0, "skin": 0 },
        ],
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": pos, "JOINTS_0": joints, "WEIGHTS_0": weights }, "indices": ind }] }],
        "skins": [{ "joints": [0, 1], "inverseBindMatrices": ibm }],
        "animations": [{
            "name": "turn",
            "samplers": [{ "input": times, "output": keys, "interpolation": "LINEAR" }],
            "channels": [{ "sampler": 0, "target": { "node": 1, "path": "rotation" } }],
        }],
    });
    (w, doc, head)
}

#[test]
fn skinned_head_turn_matches_the_demo() {
    let (w, doc, head) = skinned_bunny();
    let scene = decode(&w.glb(doc));
    let rest = scene.rig.evaluate(None, 0.0);
    let posed = at(&scene, "turn", 2.0);
    let turned = hollowface::demo::head_turn(&rest, &head, 20.0);
    let error = posed.iter().zip(&turned).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
    assert!(error < 1e-5, "max error {error}");
    // Halfway between keys: slerp, 15°.
    let half = at(&scene, "turn", 1.5);
    let turned = hollowface::demo::head_turn(&rest, &head, 15.0);
    let error = half.iter().zip(&turned).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
    assert!(error < 1e-5, "max error at 15° {error}");
}

fn rms(a: &[f64], b: &[f64]) -> f64 {
    (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
}

/// `relief --mesh bunny.glb`: the poses chosen from the clip are t = 1, 2, 3 s, the weights are the skin's
/// head weights and the angles the clip's; the same through a `.gltf` with its buffer beside it.
#[test]
fn relief_from_a_skinned_glb() {
    let tmp = TempDir::new("gltf-relief");
    let (w, doc, head) = skinned_bunny();
    std::fs::write(tmp.join("bunny.glb"), w.glb(doc.clone())).unwrap();
    let (text, bin) = w.gltf_with_file(doc, "bunny data.bin");
    std::fs::write(tmp.join("bunny.gltf"), text).unwrap();
    std::fs::write(tmp.join("bunny data.bin"), bin).unwrap();
    for (mesh, extra) in
        [("bunny.glb", vec!["--poses", "3"]), ("bunny.gltf", vec!["--times", "1,2,3", "--animation", "0"])]
    {
        let out_dir = format!("out-{mesh}");
        let mut args = vec!["relief", "--mesh", mesh, "--resolution", "96", "-o", &out_dir];
        args.extend(extra);
        let out = hollowface(tmp.path(), &args);
        assert!(out.status.success(), "{mesh}: {}", String::from_utf8_lossy(&out.stderr));
        let stdout = String::from_utf8_lossy(&out.stderr);
        assert!(stdout.contains("clip `turn`") && stdout.contains("3.000 s (by"), "{stdout}");
        let report: Value =
            serde_json::from_slice(&std::fs::read(tmp.join(&out_dir).join("report.json")).unwrap()).unwrap();
        let numbers = |v: &Value, key: &str| -> Vec<f64> {
            v.as_array()
                .unwrap()
                .iter()
                .map(|x| if key.is_empty() { x } else { &x[key] }.as_f64().unwrap())
                .collect()
        };
        let times = numbers(&report["inputs"]["clip"]["times_s"], "");
        let angles = numbers(&report["weights"]["poses"], "angle_degrees");
        assert_eq!((times.len(), angles.len()), (3, 3), "{mesh}: {times:?} {angles:?}");
        // The clip turns 10° a second; the poses farthest apart are its end (30°) and its middle (15°).
        for (t, got) in times.iter().zip(&angles) {
            assert!((got - 10.0 * t).abs() < 0.1, "{mesh}: times {times:?}, angles {angles:?}");
        }
        if mesh.ends_with("glb") {
            assert!(times.contains(&3.0) && times.contains(&1.5), "{times:?}");
            assert_eq!(report["inputs"]["clip"]["candidates"], 31);
        } else {
            assert_eq!(times, vec![1.0, 2.0, 3.0]);
        }
        let text = std::fs::read_to_string(tmp.join(&out_dir).join("weights.txt")).unwrap();
        let weights = hollowface::io::weights::decode_weights(&text, "weights.txt").unwrap();
        let error = rms(&weights, &head);
        assert!(error <= 0.05, "{mesh}: weights rms {error}");
        // The preview reads the clip's poses back from the sidecar.
        let out =
            hollowface(tmp.path(), &["preview", &out_dir, "--angles", "0", "--size", "48", "-o", "prev"]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success() && !err.contains("could not be read again"), "{mesh}: {err}");
    }
    let out =
        hollowface(tmp.path(), &["preview", "bunny.glb", "--angles", "0", "--size", "48", "-o", "prev-mesh"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

/// Bad files and options: a clear message naming the file, exit code 1, and no output folder.
#[test]
fn bad_gltf_inputs_are_refused() {
    let tmp = TempDir::new("gltf-bad");
    let (w, doc, _) = skinned_bunny();
    let glb = w.glb(doc.clone());
    std::fs::write(tmp.join("cut.glb"), &glb[..glb.len() / 2]).unwrap();
    std::fs::write(tmp.join("bunny.glb"), &glb).unwrap();
    let (text, _) = w.gltf_with_file(doc, "missing.bin");
    std::fs::write(tmp.join("lost.gltf"), text).unwrap();
    let cases: [(&[&str], &[&str]); 4] = [
        (&["--mesh", "cut.glb"], &["cut.glb", "truncated"]),
        (&["--mesh", "lost.gltf"], &["lost.gltf", "missing.bin", "could not be read"]),
        (&["--mesh", "bunny.glb", "--animation", "walk"], &["bunny.glb", "`walk`", "0: `turn`"]),
        (&["--mesh", "bunny.glb", "--times", "5"], &["--times 5", "0 to 3 s"]),
    ];
    for (args, needles) in cases {
        let mut all = vec!["relief", "-o", "out"];
        all.extend(args);
        let out = hollowface(tmp.path(), &all);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        for needle in needles {
            assert!(err.contains(needle), "{args:?}: `{needle}` missing from: {err}");
        }
        assert!(!tmp.join("out").exists(), "{args:?} left an output");
    }
}

/// A textured triangle (its image a file beside the .gltf, read through the resource reader) and a
/// coloured one: texture coordinates turned to v = 0 at the bottom, linear colours to sRGB.
#[test]
fn textures_and_vertex_colours() {
    let mut w = GltfWriter::default();
    let pos = w.floats(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0], "VEC3");
    let uv = w.floats(&[0.25, 0.25, 1.0, 0.0, 0.0, 1.0], "VEC2");
    let colour = w.floats(&[0.5, 0.0, 1.0, 0.5, 0.0, 1.0, 0.5, 0.0, 1.0], "VEC3");
    let doc = json!({
        "scenes": [{ "nodes": [0, 1] }],
        "nodes": [{ "mesh": 0 }, { "mesh": 1 }],
        "meshes": [
            { "primitives": [{ "attributes": { "POSITION": pos, "TEXCOORD_0": uv }, "material": 0 }] },
            { "primitives": [{ "attributes": { "POSITION": pos, "COLOR_0": colour } }] },
        ],
        "materials": [{ "pbrMetallicRoughness": { "baseColorTexture": { "index": 0 } } }],
        "textures": [{ "source": 0 }],
        "images": [{ "uri": "skin%20tone.png" }],
    });
    let image =
        hollowface::io::image::RgbImage { width: 2, height: 1, pixels: vec![[255, 0, 0], [0, 0, 255]] };
    let png = hollowface::io::image::encode_rgb8(&image).unwrap();
    let read = move |name: &str| if name == "skin tone.png" { Ok(png.clone()) } else { no_files(name) };
    let (text, bin) = w.gltf_with_file(doc, "t.bin");
    let reader = move |name: &str| if name == "t.bin" { Ok(bin.clone()) } else { read(name) };
    let (scene, warnings) = decode_gltf(text.as_bytes(), "t.gltf", &reader).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    let mesh = scene.mesh(scene.rig.evaluate(None, 0.0)).unwrap();
    assert!(mesh.has_texture());
    assert_eq!(mesh.corner_uv().unwrap()[0], [0.25, 0.75]);
    // The textured triangle's first corner samples the left (red) pixel.
    assert!(mesh.albedo_at(0, [1.0, 0.0, 0.0]).unwrap()[0] > 0.9);
    // The second mesh has no material: the default white one, and its vertex colours (linear 0.5 → sRGB).
    let c = mesh.vertex_colors().unwrap()[3];
    assert!((c[0] - 0.7354).abs() < 1e-3 && c[1] == 0.0 && (c[2] - 1.0).abs() < 1e-6, "{c:?}");
}

/// `--rest first`: the rest mesh is the clip's first pose; with the skinned bunny's clip starting at 0°
/// the rest is the bind pose and the poses the same.
#[test]
fn rest_pose_choice() {
    let (w, doc, _) = skinned_bunny();
    let scene = decode(&w.glb(doc));
    let clip = scene.clip(None).unwrap();
    assert_eq!(clip.range(), (0.0, 3.0));
    assert_eq!(clip.key_times(), vec![0.0, 1.0, 2.0, 3.0]);
    let first = scene.rig.evaluate(Some(clip), 0.0);
    let bind = scene.rig.evaluate(None, 0.0);
    let error = first.iter().zip(&bind).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
    assert!(error < 1e-6, "{error}");
}

/// A real exported file, when `HOLLOWFACE_GLTF_SAMPLE` names one (a rigged, animated .gltf or .glb such as
/// the Khronos sample models RiggedSimple or CesiumMan, which are not in the repository): the relief
/// command chooses three poses of its first clip and writes a relief. Skipped, with the reason, otherwise.
#[test]
fn a_real_sample_file() {
    let Some(sample) = std::env::var_os("HOLLOWFACE_GLTF_SAMPLE").map(std::path::PathBuf::from) else {
        eprintln!("skipping a_real_sample_file: HOLLOWFACE_GLTF_SAMPLE does not name a .gltf or .glb file");
        return;
    };
    if !sample.is_file() {
        eprintln!("skipping a_real_sample_file: {} is absent", sample.display());
        return;
    }
    let tmp = TempDir::new("gltf-sample");
    let mesh = sample.display().to_string();
    let out = hollowface(tmp.path(), &["relief", "--mesh", &mesh, "--resolution", "128", "-o", "out"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: Value = serde_json::from_slice(&std::fs::read(tmp.join("out/report.json")).unwrap()).unwrap();
    let times = report["inputs"]["clip"]["times_s"].as_array().unwrap().len();
    assert!(times >= 1 && report["weights"]["poses"].as_array().unwrap().len() == times, "{report}");
}
