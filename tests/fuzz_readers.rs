//! Fuzzing that stays (issue 16): every reader, given mutations of a valid input (bytes flipped, set to
//! extremes, inserted, removed, the file cut), returns a value or a clean error, never panics, and never
//! asks for a large allocation (a mutated header must not allocate gigabytes). Case counts are bounded
//! so the whole binary runs in seconds under `cargo test`.
//!
//! Its own test binary: it records the largest allocation with a global allocator.
#[path = "integration/face/common.rs"]
mod common;

use proptest::prelude::*;
use std::sync::atomic::Ordering;

use hollowface::io::image::{ImageLimits, decode_grey_with, decode_picture_with};

#[path = "alloc_counter.rs"]
mod alloc_counter;
#[path = "integration/gltf_writer.rs"]
#[allow(dead_code)]
mod gltf_writer;
use alloc_counter::{Counting, MAX_ALLOC};

#[global_allocator]
static A: Counting = Counting;

/// No allocation may exceed this: the inputs are a few KiB, the image budget below 1 Mi pixels.
const LIMIT: usize = 48 << 20;

/// The image budget of the fuzzed decoders: small, so that any header within it allocates little.
fn limits() -> ImageLimits {
    ImageLimits::with_pixels(1 << 20)
}

fn assert_small_allocs() {
    let m = MAX_ALLOC.load(Ordering::Relaxed);
    assert!(m < LIMIT, "an allocation of {m} bytes happened");
}

/// One edit of a byte string.
#[derive(Clone, Debug)]
enum Edit {
    Set(usize, u8),
    Extreme(usize, bool),
    Insert(usize, Vec<u8>),
    Remove(usize, usize),
    Cut(usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(at, b)| Edit::Set(at, b)),
        (any::<usize>(), any::<bool>()).prop_map(|(at, high)| Edit::Extreme(at, high)),
        (any::<usize>(), proptest::collection::vec(any::<u8>(), 1..12))
            .prop_map(|(at, b)| Edit::Insert(at, b)),
        (any::<usize>(), 1usize..16).prop_map(|(at, n)| Edit::Remove(at, n)),
        any::<usize>().prop_map(Edit::Cut),
    ]
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    proptest::collection::vec(edit(), 1..6)
}

/// Applies the edits (positions taken modulo the length).
fn mutate(base: &[u8], edits: &[Edit]) -> Vec<u8> {
    let mut b = base.to_vec();
    for e in edits {
        let n = b.len().max(1);
        match e {
            Edit::Set(at, v) if !b.is_empty() => b[at % n] = *v,
            Edit::Extreme(at, high) if !b.is_empty() => b[at % n] = if *high { 0xFF } else { 0 },
            Edit::Insert(at, bytes) => {
                let at = at % (b.len() + 1);
                b.splice(at..at, bytes.iter().copied());
            }
            Edit::Remove(at, len) if !b.is_empty() => {
                let at = at % n;
                b.drain(at..(at + len).min(b.len()));
            }
            Edit::Cut(at) => b.truncate(at % n),
            _ => {}
        }
    }
    b
}

fn config() -> ProptestConfig {
    ProptestConfig { cases: 300, failure_persistence: None, ..ProptestConfig::default() }
}

fn data(name: &str) -> Vec<u8> {
    std::fs::read(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name)).unwrap()
}

const OBJ: &[u8] = b"mtllib m.mtl\no a\nv 0 0 0 1 0 0\nv 1 0 0\nv 1 1 0.5\nv 0 1 0.5\nvt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\nusemtl x\nf 1/1/1 2/2/1 3/3/1 4/1/1\ng b\nf -1 -2 -3\n# caf\xe9\nl 1 2\np 3\n";
const MTL: &[u8] = b"newmtl x\nKd 1 0 0\nmap_Kd t.png\n";

fn texture_png() -> Vec<u8> {
    let image = hollowface::io::image::RgbImage { width: 2, height: 2, pixels: vec![[9, 8, 7]; 4] };
    hollowface::io::image::encode_rgb8(&image).unwrap()
}

/// A small relief folder's files by name.
fn relief_files() -> Vec<(String, Vec<u8>)> {
    use hollowface::heightfield::{Grid, HeightField};
    use hollowface::relief::{Relief, ReliefMode, lambda_field};
    let grid = Grid { width: 5, height: 4, cell_size: 0.5, origin_x: 0.0, origin_y: 2.0 };
    let n = grid.cell_count();
    let mask: Vec<bool> = (0..n).map(|k| k % 5 != 0).collect();
    let height = (0..n).map(|k| (k % 7) as f64 * 0.25).collect();
    let weight = (0..n).map(|k| (k % 3) as f64 / 2.0).collect();
    let albedo = Some(vec![[0.2, 0.4, 0.6]; n]);
    let field = HeightField { grid, height, mask, weight, albedo };
    let lambda = lambda_field(&field, ReliefMode::Object);
    let relief = Relief { field, lambda, mode: ReliefMode::Object };
    let json = serde_json::json!({});
    hollowface::io::relief_dir::encode_relief(&relief, "source", json.clone(), json).unwrap()
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn obj_and_its_mtl(obj_edits in edits(), mtl_edits in edits()) {
        let obj = mutate(OBJ, &obj_edits);
        let mtl = mutate(MTL, &mtl_edits);
        let png = texture_png();
        let reader = |name: &str| -> std::io::Result<Vec<u8>> {
            if name.ends_with(".png") { Ok(png.clone()) } else { Ok(mtl.clone()) }
        };
        let _ = hollowface::io::obj::decode_obj(&obj, "fuzz.obj", &reader);
        let _ = hollowface::io::obj::decode_obj_positions(&obj, "fuzz.obj");
        assert_small_allocs();
    }

    #[test]
    fn stl_binary_and_ascii(e in edits()) {
        let solid = hollowface::solid::Solid {
            positions: vec![
                hollowface::math::Vec3::new(0.0, 0.0, 0.0),
                hollowface::math::Vec3::new(1.0, 0.0, 0.0),
                hollowface::math::Vec3::new(0.0, 1.0, 0.0),
                hollowface::math::Vec3::new(0.0, 0.0, 1.0),
            ],
            triangles: vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]],
            origin: hollowface::math::Vec3::zeros(),
        };
        let binary = hollowface::io::stl::encode_stl(&solid).unwrap();
        let _ = hollowface::io::stl::decode_stl(&mutate(&binary, &e), "fuzz.stl");
        let ascii = b"solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n";
        let _ = hollowface::io::stl::decode_stl(&mutate(ascii, &e), "fuzz.stl");
        assert_small_allocs();
    }

    #[test]
    fn relief_folder(which in 0usize..5, e in edits()) {
        let mut files = relief_files();
        let k = which % files.len();
        files[k].1 = mutate(&files[k].1, &e);
        let read = |name: &str| -> hollowface::Result<Vec<u8>> {
            files.iter().find(|(n, _)| n == name).map(|(_, b)| b.clone()).ok_or_else(|| {
                hollowface::Error::new(hollowface::ErrorKind::Io, format!("no {name}"))
            })
        };
        let _ = hollowface::io::relief_dir::decode_relief_with(&read, &limits());
        assert_small_allocs();
    }

    #[test]
    fn png_and_jpeg(e in edits()) {
        let grey = hollowface::io::image::encode_grey16(7, 5, &[1234; 35]).unwrap();
        let _ = decode_grey_with(&mutate(&grey, &e), &limits());
        let _ = decode_picture_with(&mutate(&texture_png(), &e), &limits());
        let _ = decode_picture_with(&mutate(&data("checker.png"), &e), &limits());
        let _ = decode_picture_with(&mutate(&data("small.jpg"), &e), &limits());
        assert_small_allocs();
    }

    #[test]
    fn profile_toml(e in edits()) {
        for name in ["prusa-mk4.toml", "a4.toml", "canvas-oil.toml"] {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles").join(name);
            let text = mutate(&std::fs::read(path).unwrap(), &e);
            let _ = hollowface::io::profile::decode_profile(&String::from_utf8_lossy(&text), name);
        }
        assert_small_allocs();
    }

    #[test]
    fn face_space_files(e in edits()) {
        let model = common::tiny_full_model(false);
        let eos = hollowface::face::eos::write_morphable_model(&model).unwrap();
        let ours = hollowface::face::format::write_facespace(&model);
        let _ = hollowface::io::face_space::decode_face_space(&mutate(&eos, &e), "fuzz.bin");
        let _ = hollowface::io::face_space::decode_face_space(&mutate(&ours, &e), "fuzz.hfs");
        assert_small_allocs();
    }

    #[test]
    fn landmark_files(e in edits()) {
        let pts = b"version: 1\nn_points: 3\n{\n1.5 2.5\n3 4\n5 6\n}\n";
        let json = b"{\"points\": [[1, 2], [3.5, 4], [5, 6e3]]}";
        let vertex = b"# ibug vertex\n1 10\n2 20\n34 300\n";
        let map = b"[landmark_mappings]\n1 = 10\n2 = 20 # two\n[contour_landmarks]\nright = [ 1,\n 2 ]\nleft = [3]\n";
        let text = |b: &[u8]| String::from_utf8_lossy(&mutate(b, &e)).into_owned();
        let _ = hollowface::io::landmarks::decode_landmarks(&text(pts), "fuzz.pts");
        let _ = hollowface::io::landmarks::decode_landmarks(&text(json), "fuzz.json");
        let _ = hollowface::io::landmarks::decode_vertex_landmarks(&text(vertex), "fuzz.txt");
        let _ = hollowface::face::align::parse_landmark_map(&text(map));
        let _ = hollowface::face::align::parse_model_contours(&text(b"{\"right_contour\": [1, 2], \"left_contour\": [3]}"));
        let _ = hollowface::io::weights::decode_weights(&text(b"# w\n0\n0.5\n1\n"), "fuzz.txt");
        assert_small_allocs();
    }
}

/// A small skinned, morphed and animated glTF: two triangles (a strip) on a two-joint skin, one morph
/// target, a clip turning the second joint (linear) and one setting the weight (cubic spline), as `.glb`
/// and as `.gltf` with its buffer in a data URI.
fn gltf_files() -> (Vec<u8>, Vec<u8>) {
    let mut w = gltf_writer::GltfWriter::default();
    let pos = w.floats(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0], "VEC3");
    let target = w.floats(&[0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], "VEC3");
    let ind = w.indices(&[0, 1, 2, 3]);
    let joints = w.u16s(&[0, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1, 1, 0, 0], "VEC4");
    let weights =
        w.floats(&[0.5, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.7, 0.3, 0.0, 0.0], "VEC4");
    let times = w.floats(&[0.0, 1.0], "SCALAR");
    let turn = w.floats(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.6, 0.8], "VEC4");
    let spline = w.floats(&[0.0, 0.0, 1.0, 0.0, 1.0, 0.0], "SCALAR");
    let doc = serde_json::json!({
        "scenes": [{ "nodes": [0, 2] }],
        "nodes": [{ "children": [1] }, { "translation": [0.0, 1.0, 0.0] }, { "mesh": 0, "skin": 0 }],
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": pos, "JOINTS_0": joints, "WEIGHTS_0": weights }, "indices": ind, "mode": 5, "targets": [{ "POSITION": target }] }] }],
        "skins": [{ "joints": [0, 1] }],
        "animations": [
            { "samplers": [{ "input": times, "output": turn }], "channels": [{ "sampler": 0, "target": { "node": 1, "path": "rotation" } }] },
            { "samplers": [{ "input": times, "output": spline, "interpolation": "CUBICSPLINE" }], "channels": [{ "sampler": 0, "target": { "node": 2, "path": "weights" } }] },
        ],
    });
    (w.glb(doc.clone()), w.gltf_embedded(doc).into_bytes())
}

/// Decodes a glTF and, when it reads, evaluates every clip and builds the mesh.
fn decode_and_evaluate(bytes: &[u8]) {
    let none = |_: &str| -> std::io::Result<Vec<u8>> { Err(std::io::ErrorKind::NotFound.into()) };
    if let Ok((scene, _)) = hollowface::io::gltf::decode_gltf(bytes, "fuzz.glb", &none) {
        for t in [-1.0, 0.0, 0.3, 1.0, 5.0] {
            for clip in &scene.rig.clips {
                let _ = scene.mesh(scene.rig.evaluate(Some(clip), t));
            }
        }
        let _ = scene.mesh(scene.rig.evaluate(None, 0.0));
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn gltf_and_glb(e in edits()) {
        let (glb, gltf) = gltf_files();
        decode_and_evaluate(&mutate(&glb, &e));
        decode_and_evaluate(&mutate(&gltf, &e));
        assert_small_allocs();
    }
}

/// The mutations reach the readers' error paths: a property that only ever saw valid inputs would prove
/// nothing.
#[test]
fn mutations_make_errors() {
    let png = texture_png();
    let broken = mutate(&png, &[Edit::Cut(20)]);
    assert!(decode_picture_with(&broken, &limits()).is_err());
    let lying = mutate(&png, &[Edit::Set(16, 0x7F)]);
    let err = decode_picture_with(&lying, &limits()).unwrap_err().to_string();
    assert!(err.contains("more than hollowface decodes") || err.contains("not a readable PNG"), "{err}");
    // The glTF base reads, and cutting it is an error.
    let (glb, gltf) = gltf_files();
    let none = |_: &str| -> std::io::Result<Vec<u8>> { Err(std::io::ErrorKind::NotFound.into()) };
    for bytes in [&glb, &gltf] {
        let (scene, _) = hollowface::io::gltf::decode_gltf(bytes, "t.glb", &none).unwrap();
        assert_eq!(scene.rig.clips.len(), 2);
        assert!(
            hollowface::io::gltf::decode_gltf(&mutate(bytes, &[Edit::Cut(bytes.len() - 40)]), "t", &none)
                .is_err()
        );
    }
    assert_small_allocs();
}
