//! The browser viewer as one self-contained HTML page: a [`ViewerScene`] in, bytes out.
//!
//! The page is `assets/viewer/viewer.html` with `assets/viewer/viewer.js` (our own WebGL 2 viewer, no
//! library) inlined, the scene as JSON (the mesh as base64 of little-endian `u16` vertex triples
//! `(column, row, height quantised over the vertices' range)` and `u32` triangles) and the textures and
//! pose thumbnails as PNG data URIs. Nothing is fetched from the network.

use crate::error::{Error, ErrorKind, Result};
use crate::io::image::{RgbImage, encode_rgb8};
use crate::preview::viewer::ViewerScene;
use base64::Engine;
use serde_json::json;

/// What the depth shown is: a relief folder keeps the relief's own depth, which a print compresses.
const DEPTH_NOTE: &str = "That depth is the input's own: for a relief folder, the relief before any print. \
    The print command makes it shallower (1/40 of its height by default: 2.5 mm on a 100 mm print) and keeps \
    the turn of the hollow parts; preview the printed STL to see the print itself.";
const TEMPLATE: &str = include_str!("../../assets/viewer/viewer.html");
const SCRIPT: &str = include_str!("../../assets/viewer/viewer.js");

fn base64(bytes: &[u8]) -> String {
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

/// Text escaped for HTML.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The mesh's vertices and triangles as little-endian bytes (see the module docs).
fn mesh_bytes(scene: &ViewerScene) -> (Vec<u8>, Vec<u8>) {
    let d = &scene.decimation;
    let [zlo, zhi] = scene.z_range_mm;
    let step = if zhi > zlo { (zhi - zlo) / 65535.0 } else { 1.0 };
    let mut vertices = Vec::with_capacity(6 * d.cells.len());
    for (c, p) in d.cells.iter().zip(&d.positions) {
        let q = ((p[2] as f64 * scene.scale - zlo) / step).round().clamp(0.0, 65535.0) as u16;
        for v in [c[0] as u16, c[1] as u16, q] {
            vertices.extend_from_slice(&v.to_le_bytes());
        }
    }
    let mut triangles = Vec::with_capacity(12 * d.triangles.len());
    for t in &d.triangles {
        for v in t {
            triangles.extend_from_slice(&v.to_le_bytes());
        }
    }
    (vertices, triangles)
}

fn png64(image: &RgbImage) -> Result<String> {
    Ok(base64(&encode_rgb8(image)?))
}

/// The viewer page of `scene`, titled `title`.
pub fn encode_viewer(scene: &ViewerScene, title: &str) -> Result<Vec<u8>> {
    if scene.grid.width > 65535 || scene.grid.height > 65535 {
        return Err(Error::new(ErrorKind::Internal, "the viewer's grid is wider than its u16 vertices"));
    }
    let (vertices, triangles) = mesh_bytes(scene);
    let g = scene.grid;
    let s = g.cell_size * scene.scale;
    let f = scene.texel_cells;
    let guide = &scene.guide;
    let light = scene.light.direction;
    let data = json!({
        "mesh": {
            "vertices": base64(&vertices),
            "triangles": base64(&triangles),
            // Texture coordinates are (cell + 0.5) / these: the textures' texels times the cells per texel.
            "width": scene.albedo.width * f,
            "height": scene.albedo.height * f,
            "cell_mm": s,
            "origin_mm": [g.origin_x * scene.scale, g.origin_y * scene.scale],
            "z_min_mm": scene.z_range_mm[0],
            "z_max_mm": scene.z_range_mm[1],
        },
        "target_mm": [scene.target_mm.x, scene.target_mm.y, scene.target_mm.z],
        "radius_mm": scene.radius_mm,
        "fov_degrees": scene.fov_degrees,
        "walk_degrees": (1.5 * guide.yaw_range_degrees).min(60.0),
        "light": { "direction": [light.x, light.y, light.z], "ambient": scene.light.ambient },
        "background": [1.0, 1.0, 1.0],
        "guide": guide,
        "report": scene.report,
    });
    // JSON inside a <script> element must not close it.
    let data = serde_json::to_string(&data)
        .map_err(|e| Error::new(ErrorKind::Internal, format!("viewer scene: {e}")))?
        .replace("</", "<\\/");
    let list =
        |items: Vec<String>| items.iter().map(|i| format!("<li>{}</li>", escape(i))).collect::<String>();
    let mut poses = String::new();
    for (name, image) in &scene.poses {
        poses.push_str(&format!(
            "<figure><img alt=\"{0}\" src=\"data:image/png;base64,{1}\"><figcaption>{0}</figcaption></figure>",
            escape(name),
            png64(image)?
        ));
    }
    if poses.is_empty() {
        poses = "<p>The relief's source animation was not available.</p>".into();
    }
    let sources = guide.sources.iter().map(|s| format!("{} Used for: {}.", s.citation, s.used_for)).collect();
    let [w, h, d] = scene.report.object_mm;
    let one_eye = "With both eyes open, stereo tells you the hollow parts are hollow; with one eye closed (or \
                   through a phone's camera) they turn as you walk.";
    let mesh = format!(
        "{} triangles, within {:.3} mm of the relief",
        scene.report.triangle_count, scene.report.max_error_mm
    );
    let fill = [
        ("{{TITLE}}", escape(title)),
        ("{{SIZE}}", format!("{w:.0} × {h:.0} mm, {d:.1} mm deep")),
        ("{{DEPTH_NOTE}}", escape(DEPTH_NOTE)),
        ("{{ONE_EYE}}", escape(one_eye)),
        ("{{GUIDE}}", list(guide.lines.clone()) + &list(guide.derivation.clone())),
        ("{{POSES}}", poses),
        ("{{SOURCES}}", list(sources)),
        ("{{VERSION}}", env!("CARGO_PKG_VERSION").to_string()),
        ("{{MESH}}", escape(&mesh)),
        ("{{TEX_ALBEDO}}", png64(&scene.albedo)?),
        ("{{TEX_NORMAL}}", png64(&scene.normal)?),
        ("{{TEX_W}}", png64(&scene.heat_w)?),
        ("{{TEX_LAMBDA}}", png64(&scene.heat_lambda)?),
        ("{{SCENE}}", data),
        ("{{SCRIPT}}", SCRIPT.to_string()),
    ];
    let mut page = TEMPLATE.to_string();
    for (key, value) in fill {
        page = page.replacen(key, &value, if key == "{{TITLE}}" { 2 } else { 1 });
    }
    Ok(page.into_bytes())
}
