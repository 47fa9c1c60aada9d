//! 3MF prints, read back from the written file: a valid zip of XML parts, millimetres, a closed and
//! consistently oriented mesh placed as the STL, the texture or the palette, and PrusaSlicer slicing it.

use super::obj_path;
use super::util::{TempDir, hollowface, small_relief};
use std::collections::{BTreeMap, HashMap};
use std::io::Read;
use std::path::Path;
use std::process::Command;

const CORE: &str = "http://schemas.microsoft.com/3dmanufacturing/core/2015/02";
const MATERIAL: &str = "http://schemas.microsoft.com/3dmanufacturing/material/2015/02";
const SLIC3RPE: &str = "http://schemas.slic3r.org/3mf/2017/06";

/// The entries of a zip file by name.
fn unzip(path: &Path) -> BTreeMap<String, Vec<u8>> {
    let bytes = std::fs::read(path).unwrap();
    let mut archive = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
    let mut out = BTreeMap::new();
    for i in 0..archive.len() {
        let mut f = archive.by_index(i).unwrap();
        let name = f.name().unwrap().to_string();
        let method = f.compression();
        assert!(
            matches!(method, zip::CompressionMethod::Stored | zip::CompressionMethod::Deflated),
            "{name}: {method:?}"
        );
        let mut data = Vec::new();
        f.read_to_end(&mut data).unwrap();
        out.insert(name, data);
    }
    out
}

fn text<'a>(parts: &'a BTreeMap<String, Vec<u8>>, name: &str) -> &'a str {
    std::str::from_utf8(parts.get(name).unwrap_or_else(|| panic!("no part {name}: {:?}", parts.keys())))
        .unwrap()
}

/// The relationship targets of a relationships part, by type.
fn relationships(xml: &str) -> Vec<(String, String)> {
    let doc = roxmltree::Document::parse(xml).unwrap();
    doc.descendants()
        .filter(|n| n.has_tag_name("Relationship"))
        .map(|n| (n.attribute("Type").unwrap().to_string(), n.attribute("Target").unwrap().to_string()))
        .collect()
}

/// The vertices and triangles of the model's one object, checked closed, consistently oriented and
/// outward (positive volume).
fn checked_mesh(model: &roxmltree::Document) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let num = |n: roxmltree::Node, a: &str| n.attribute(a).unwrap().parse::<f64>().unwrap();
    let vertices: Vec<[f64; 3]> = model
        .descendants()
        .filter(|n| n.has_tag_name((CORE, "vertex")))
        .map(|n| [num(n, "x"), num(n, "y"), num(n, "z")])
        .collect();
    let index = |n: roxmltree::Node, a: &str| n.attribute(a).unwrap().parse::<usize>().unwrap();
    let triangles: Vec<[usize; 3]> = model
        .descendants()
        .filter(|n| n.has_tag_name((CORE, "triangle")))
        .map(|n| [index(n, "v1"), index(n, "v2"), index(n, "v3")])
        .collect();
    assert!(triangles.len() >= 4);
    let mut edges: HashMap<(usize, usize), usize> = HashMap::new();
    for t in &triangles {
        assert!(t.iter().all(|&v| v < vertices.len()) && t[0] != t[1] && t[1] != t[2] && t[0] != t[2]);
        for k in 0..3 {
            *edges.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    for (&(a, b), &n) in &edges {
        assert_eq!(n, 1, "directed edge {a}→{b} in {n} triangles");
        assert_eq!(edges.get(&(b, a)), Some(&1), "edge {a}→{b} has no reverse");
    }
    let volume: f64 = triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| vertices[i]);
            (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0]))
                / 6.0
        })
        .sum();
    assert!(volume > 0.0, "volume {volume}");
    (vertices, triangles)
}

fn bounds(points: impl Iterator<Item = [f64; 3]>) -> ([f64; 3], [f64; 3]) {
    points.fold(([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]), |(lo, hi), p| {
        (std::array::from_fn(|i| lo[i].min(p[i])), std::array::from_fn(|i| hi[i].max(p[i])))
    })
}

fn report(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

#[test]
fn three_mf_prints_are_closed_millimetre_meshes_placed_as_the_stl() {
    let tmp = TempDir::new("3mf");
    small_relief(&tmp);
    let print = ["print", "d", "--profile", "prusa-mk4", "--height-mm", "60", "-q"];
    for o in [&["-o", "s/bunny.stl"][..], &["-o", "m/bunny.3mf"], &["-o", "f/bunny.x", "--format", "3mf"]] {
        let out = hollowface(tmp.path(), &[&print[..], o].concat());
        assert!(out.status.success(), "{o:?}: {}", String::from_utf8_lossy(&out.stderr));
    }
    assert_eq!(
        std::fs::read(tmp.join("m/bunny.3mf")).unwrap(),
        std::fs::read(tmp.join("f/bunny.x")).unwrap()
    );
    let parts = unzip(&tmp.join("m/bunny.3mf"));
    assert_eq!(parts.keys().collect::<Vec<_>>(), ["3D/3dmodel.model", "[Content_Types].xml", "_rels/.rels"]);
    let types = roxmltree::Document::parse(text(&parts, "[Content_Types].xml")).unwrap();
    let defaults: HashMap<&str, &str> = types
        .descendants()
        .filter(|n| n.has_tag_name("Default"))
        .map(|n| (n.attribute("Extension").unwrap(), n.attribute("ContentType").unwrap()))
        .collect();
    assert_eq!(defaults["model"], "application/vnd.ms-package.3dmanufacturing-3dmodel+xml");
    assert_eq!(defaults["rels"], "application/vnd.openxmlformats-package.relationships+xml");
    let rels = relationships(text(&parts, "_rels/.rels"));
    assert_eq!(
        rels,
        [(
            "http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel".to_string(),
            "/3D/3dmodel.model".to_string()
        )]
    );
    let model = roxmltree::Document::parse(text(&parts, "3D/3dmodel.model")).unwrap();
    let root = model.root_element();
    assert!(root.has_tag_name((CORE, "model")));
    assert_eq!(root.attribute("unit"), Some("millimeter"));
    let objects: Vec<_> = model.descendants().filter(|n| n.has_tag_name((CORE, "object"))).collect();
    assert_eq!(objects.len(), 1);
    assert_eq!(objects[0].attribute("type"), Some("model"));
    let items: Vec<_> = model.descendants().filter(|n| n.has_tag_name((CORE, "item"))).collect();
    assert_eq!(items.len(), 1);
    assert_eq!(items[0].attribute("objectid"), objects[0].attribute("id"));
    assert_eq!(items[0].attribute("transform"), None);
    let (vertices, triangles) = checked_mesh(&model);
    // The same solid, where the STL has it, to the STL's f32 precision.
    let stl = std::fs::read(tmp.join("s/bunny.stl")).unwrap();
    let stl = hollowface::io::stl::decode_stl(&stl, "bunny.stl").unwrap();
    assert_eq!(stl.triangle_count(), triangles.len());
    let (lo, hi) = bounds(vertices.iter().copied());
    let (slo, shi) = bounds(stl.positions().iter().map(|p| [p.x, p.y, p.z]));
    for i in 0..3 {
        assert!(
            (lo[i] - slo[i]).abs() < 1e-4 && (hi[i] - shi[i]).abs() < 1e-4,
            "{lo:?} {hi:?} vs {slo:?} {shi:?}"
        );
    }
    // The plate is the object (its raised part 60 mm tall, the outline within 5 % of that) and the 3 mm
    // margins.
    let r = report(&tmp.join("m/bunny.json"));
    let object = r["print"]["object_mm"][1].as_f64().unwrap();
    let visible = r["print"]["visible_mm"].as_f64().unwrap();
    assert!((visible - 60.0).abs() < 1e-6 && (object - 60.0).abs() <= 3.0, "{visible} {object}");
    assert!(
        lo.iter().all(|&v| v.abs() < 1e-4) && (hi[1] - lo[1] - (object + 6.0)).abs() < 1.0,
        "{lo:?} {hi:?}"
    );
    assert_eq!(r["output"]["format"], "3mf");
    assert_eq!(r["output"]["triangle_count"], triangles.len());
    assert_eq!(r["output"]["colour"], serde_json::Value::Null);
    assert_eq!(r["files"][0], "bunny.3mf");
    assert_eq!(report(&tmp.join("s/bunny.json"))["output"]["format"], "stl");
}

/// A relief of the textured quad (a 2 × 2 checker: red, green, blue, white) in `dir`.
fn quad_relief(tmp: &TempDir, dir: &str) {
    let (mesh, weights) = (obj_path("quad_textured.obj"), obj_path("quad_weights.txt"));
    let args = ["relief", "--mesh", &mesh, "--weights", &weights, "--resolution", "64", "-o", dir, "-q"];
    let out = hollowface(tmp.path(), &args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn coloured_three_mfs_carry_the_texture_or_a_palette() {
    let tmp = TempDir::new("3mf-colour");
    quad_relief(&tmp, "q");
    let print = ["print", "q", "--profile", "prusa-mk4", "--height-mm", "40", "-q"];
    let out = hollowface(tmp.path(), &[&print[..], &["-o", "t.3mf"]].concat());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let parts = unzip(&tmp.join("t.3mf"));
    let texture = &parts["3D/Textures/albedo.png"];
    assert!(texture.starts_with(b"\x89PNG"));
    assert!(text(&parts, "[Content_Types].xml").contains("Extension=\"png\""));
    let rels = relationships(text(&parts, "3D/_rels/3dmodel.model.rels"));
    assert_eq!(rels[0].1, "/3D/Textures/albedo.png");
    assert!(rels[0].0.ends_with("/3dtexture"));
    let model = roxmltree::Document::parse(text(&parts, "3D/3dmodel.model")).unwrap();
    let (vertices, _) = checked_mesh(&model);
    let t2d = model.descendants().find(|n| n.has_tag_name((MATERIAL, "texture2d"))).unwrap();
    assert_eq!(t2d.attribute("path"), Some("/3D/Textures/albedo.png"));
    let group = model.descendants().find(|n| n.has_tag_name((MATERIAL, "texture2dgroup"))).unwrap();
    assert_eq!(group.attribute("texid"), t2d.attribute("id"));
    let coords: Vec<_> = group.children().filter(|n| n.has_tag_name((MATERIAL, "tex2coord"))).collect();
    assert_eq!(coords.len(), vertices.len());
    for c in &coords {
        let uv = ["u", "v"].map(|a| c.attribute(a).unwrap().parse::<f64>().unwrap());
        assert!(uv.iter().all(|t| (0.0..=1.0).contains(t)), "{uv:?}");
    }
    let object = model.descendants().find(|n| n.has_tag_name((CORE, "object"))).unwrap();
    assert_eq!(object.attribute("pid"), group.attribute("id"));
    for t in model.descendants().filter(|n| n.has_tag_name((CORE, "triangle"))) {
        assert_eq!(t.attribute("p1"), t.attribute("v1"));
        assert_eq!(t.attribute("p3"), t.attribute("v3"));
    }
    // Three filament colours.
    let out = hollowface(tmp.path(), &[&print[..], &["-o", "p.3mf", "--colours", "3"]].concat());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let parts = unzip(&tmp.join("p.3mf"));
    assert!(!parts.contains_key("3D/Textures/albedo.png"));
    let model = roxmltree::Document::parse(text(&parts, "3D/3dmodel.model")).unwrap();
    checked_mesh(&model);
    let bases: Vec<_> = model.descendants().filter(|n| n.has_tag_name((CORE, "base"))).collect();
    assert_eq!(bases.len(), 3);
    for b in &bases {
        let c = b.attribute("displaycolor").unwrap();
        assert!(c.len() == 7 && c.starts_with('#') && u32::from_str_radix(&c[1..], 16).is_ok(), "{c}");
    }
    let group = model.descendants().find(|n| n.has_tag_name((CORE, "basematerials"))).unwrap();
    let object = model.descendants().find(|n| n.has_tag_name((CORE, "object"))).unwrap();
    assert_eq!(object.attribute("pid"), group.attribute("id"));
    let painting =
        model.root_element().children().find(|n| n.attribute("name") == Some("slic3rpe:MmPaintingVersion"));
    assert_eq!(painting.and_then(|n| n.text()), Some("1"));
    let mut used = [0; 3];
    for t in model.descendants().filter(|n| n.has_tag_name((CORE, "triangle"))) {
        let k: usize = t.attribute("p1").unwrap().parse().unwrap();
        assert!(k < 3);
        used[k] += 1;
        let code = ["4", "8", "0C"][k];
        assert_eq!(t.attribute((SLIC3RPE, "mmu_segmentation")), Some(code));
        assert_eq!(t.attribute("paint_color"), Some(code));
    }
    assert!(used.iter().all(|&n| n > 0), "{used:?}");
    let r = report(&tmp.join("p.json"));
    assert_eq!(r["output"]["colour"]["palette"].as_array().unwrap().len(), 3);
    assert_eq!(r["output"]["colour"]["asked"], 3);
    // The textured OBJ alone, by its extension.
    let out = hollowface(tmp.path(), &[&print[..], &["-o", "o/q.obj"]].concat());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let mut files: Vec<_> =
        std::fs::read_dir(tmp.join("o")).unwrap().map(|e| e.unwrap().file_name()).collect();
    files.sort();
    assert_eq!(files, [".hollowface-outputs.json", "q.json", "q.mtl", "q.obj", "q.png"]);
    let (mesh, warnings) = hollowface::io::obj::load_obj(&tmp.join("o/q.obj")).unwrap();
    assert!(warnings.is_empty() && mesh.has_texture(), "{warnings:?}");
    assert_eq!(report(&tmp.join("o/q.json"))["output"]["format"], "obj");
}

#[test]
fn prusa_slicer_slices_the_three_mfs() {
    if Command::new("prusa-slicer").arg("--help").output().is_err() {
        eprintln!(
            "skipping prusa_slicer_slices_the_three_mfs: prusa-slicer is not installed (apt-get install prusa-slicer)"
        );
        return;
    }
    let tmp = TempDir::new("3mf-prusa");
    quad_relief(&tmp, "q");
    let print = ["print", "q", "--profile", "prusa-mk4", "--height-mm", "40", "-q"];
    for o in [&["-o", "t.3mf"][..], &["-o", "p.3mf", "--colours", "4"]] {
        let out = hollowface(tmp.path(), &[&print[..], o].concat());
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let slice = |model: &str, gcode: &str, extra: &[&str]| {
        let out = Command::new("prusa-slicer")
            .current_dir(tmp.path())
            .args(["--export-gcode", "--output", gcode])
            .args(extra)
            .arg(model)
            .output()
            .unwrap();
        assert!(out.status.success(), "{model}: {}", String::from_utf8_lossy(&out.stderr));
        let gcode = std::fs::read_to_string(tmp.join(gcode)).unwrap();
        assert!(gcode.lines().any(|l| l.starts_with("G1 ") && l.contains(" E")), "{model}: no extrusion");
        gcode
    };
    slice("t.3mf", "t.gcode", &[]);
    // With four extruders the painted colours become four tools.
    let four = ["--nozzle-diameter", "0.4,0.4,0.4,0.4", "--use-relative-e-distances", "--wipe-tower"];
    let gcode = slice("p.3mf", "p.gcode", &four);
    for tool in ["T0", "T1", "T2", "T3"] {
        assert!(gcode.lines().any(|l| l.trim() == tool), "the painted 3mf never uses {tool}");
    }
}

#[test]
fn bad_three_mf_options_are_reported_clearly() {
    let tmp = TempDir::new("3mf-bad");
    quad_relief(&tmp, "q");
    for (extra, needle) in [
        (&["-o", "x.3mf", "--colours", "1"][..], "--colours 1: give 2 to 16"),
        (&["-o", "x.3mf", "--colours", "17"], "--colours 17: give 2 to 16"),
        (&["-o", "x.stl", "--colours", "3"], "use -o NAME.3mf or --format 3mf"),
        (&["-o", "x.3mf", "--format", "obj", "--colours", "3"], "written as OBJ"),
    ] {
        let args = [&["print", "q", "--profile", "prusa-mk4", "--height-mm", "40"][..], extra].concat();
        let out = hollowface(tmp.path(), &args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains(needle), "{args:?}: `{stderr}` lacks `{needle}`");
        assert!(!tmp.join("x.3mf").exists() && !tmp.join("x.stl").exists() && !tmp.join("x.json").exists());
    }
    let out =
        hollowface(tmp.path(), &["print", "q", "--profile", "prusa-mk4", "-o", "x.3mf", "--format", "amf"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("possible values: stl, 3mf, obj"), "{stderr}");
    assert!(!tmp.join("x.3mf").exists());
}
