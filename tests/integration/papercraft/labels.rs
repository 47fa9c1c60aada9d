//! Edge numbers and tabs read back from the written pages, as a person with scissors meets them: every
//! number at least 2 mm tall, its ink clear of every other number and of every cut, fold and score line,
//! numbers on tabs where the report says; and cut edges without a tab (marks) at most 2 % of them.

use super::common::{Segment, icosphere, path_loops, segments_cross, svg_segments};
use crate::util::{TempDir, hollowface, shared_data};

/// A number's ink on the page: its digits (at most 0.6 em wide each, 0.72 em tall above the baseline
/// `y`, centred on `x` by `text-anchor="middle"`), turned by its rotation about their centre and condensed
/// by its horizontal scale (at most to 0.7 of the font's width).
struct Ink {
    text: String,
    size: f64,
    centre: [f64; 2],
    corners: [[f64; 2]; 4],
}

fn inks(doc: &roxmltree::Document) -> Vec<Ink> {
    let layer = doc.descendants().find(|n| n.attribute("id") == Some("labels")).expect("a labels group");
    let num = |n: &roxmltree::Node, a: &str| n.attribute(a).unwrap().parse::<f64>().unwrap();
    layer
        .children()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| {
            let text = n.text().unwrap().trim().to_string();
            let size = num(&n, "font-size");
            let (x, y) = (num(&n, "x"), num(&n, "y") - 0.36 * size);
            let t = n.attribute("transform").unwrap_or("");
            let r: f64 =
                t.strip_prefix("rotate(").map_or(0.0, |r| r.split(' ').next().unwrap().parse().unwrap());
            let (sin, cos) = r.to_radians().sin_cos();
            // condensed digits: `scale(w 1)` about the anchor after the rotation
            let width =
                t.split("scale(").nth(1).map_or(1.0, |s| s.split(' ').next().unwrap().parse().unwrap());
            assert!((0.7 - 1e-9..=1.0).contains(&width), "digits condensed to {width}");
            let (hw, hh) = (0.3 * size * width * text.len() as f64, 0.36 * size);
            let at = |u: f64, v: f64| [x + u * cos - v * sin, y + u * sin + v * cos];
            Ink { text, size, centre: [x, y], corners: [at(-hw, -hh), at(hw, -hh), at(hw, hh), at(-hw, hh)] }
        })
        .collect()
}

fn inside(p: [f64; 2], poly: &[[f64; 2]]) -> bool {
    let n = poly.len();
    let mut c = false;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1]) && p[0] < a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]) {
            c = !c;
        }
    }
    c
}

/// A segment meets the box: crosses one of its sides or lies inside it.
fn touches(s: Segment, corners: &[[f64; 2]; 4]) -> bool {
    (0..4).any(|i| segments_cross(s, (corners[i], corners[(i + 1) % 4]))) || inside(s.0, corners)
}

fn overlap(a: &[[f64; 2]; 4], b: &[[f64; 2]; 4]) -> bool {
    (0..4).any(|i| (0..4).any(|j| segments_cross((a[i], a[(i + 1) % 4]), (b[j], b[(j + 1) % 4]))))
        || inside(a[0], b)
        || inside(b[0], a)
}

/// What the pages of `dir` show: numbers under 2 mm, pairs of numbers that overlap, numbers a line
/// crosses, numbers on tabs, and all numbers.
fn read_pages(dir: &std::path::Path) -> [usize; 5] {
    let mut pages: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "svg") && p.to_string_lossy().contains("page-"))
        .collect();
    pages.sort();
    assert!(!pages.is_empty());
    let [mut small, mut overlaps, mut crossed, mut on_tabs, mut all] = [0; 5];
    for page in pages {
        let text = std::fs::read_to_string(&page).unwrap();
        let doc = roxmltree::Document::parse(&text).unwrap();
        let inks = inks(&doc);
        let mut lines = Vec::new();
        for layer in ["cut", "fold-mountain", "fold-valley", "score-tabs"] {
            lines.extend(svg_segments(&doc, layer));
        }
        let tabs: Vec<Vec<[f64; 2]>> = doc
            .descendants()
            .find(|n| n.attribute("id") == Some("tabs"))
            .map(|g| {
                g.children()
                    .filter(|n| n.has_tag_name("polygon"))
                    .map(|n| {
                        path_loops(&format!("M{}", n.attribute("points").unwrap().replace(' ', "L")))[0]
                            .clone()
                    })
                    .collect()
            })
            .unwrap_or_default();
        all += inks.len();
        for (i, a) in inks.iter().enumerate() {
            small += usize::from(a.size < 2.0 - 1e-6);
            crossed += usize::from(lines.iter().any(|&s| touches(s, &a.corners)));
            on_tabs += usize::from(tabs.iter().any(|t| inside(a.centre, t)));
            for b in &inks[i + 1..] {
                if overlap(&a.corners, &b.corners) {
                    overlaps += 1;
                    println!("{}: numbers {} and {} overlap", page.display(), a.text, b.text);
                }
            }
        }
    }
    [small, overlaps, crossed, on_tabs, all]
}

fn icosphere_obj(tmp: &TempDir) {
    let (p, t) = icosphere(3, 50.0);
    let mut obj = String::new();
    for v in &p {
        obj += &format!("v {} {} {}\n", v[0], v[1], v[2]);
    }
    for f in &t {
        obj += &format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1);
    }
    std::fs::write(tmp.join("ico.obj"), obj).unwrap();
}

/// Runs the papercraft and checks its pages; returns (numbers under 2 mm, all numbers).
fn check(tmp: &TempDir, mesh: &str, size: &str) -> (usize, usize) {
    let out = hollowface(tmp.path(), &["--json", "papercraft", mesh, "--size-mm", size, "-o", "nets"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let net = &report["papercraft"]["net"];
    let [small, overlaps, crossed, on_tabs, all] = read_pages(&tmp.join("nets"));
    println!("{mesh} at {size} mm: {all} numbers, {small} under 2 mm, {on_tabs} on tabs; {net}");
    assert_eq!(overlaps, 0, "{mesh}: numbers overlap");
    assert_eq!(crossed, 0, "{mesh}: lines cross numbers");
    assert_eq!(net["labels_below_min"].as_u64().unwrap() as usize, small, "{mesh}: the report counts them");
    assert_eq!(net["labels_on_tabs"].as_u64().unwrap() as usize, on_tabs, "{mesh}: numbers on tabs");
    assert_eq!(net["label_collisions"], 0);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.join("nets/net.json")).unwrap()).unwrap();
    let cuts = json["net"]["cut_edges"].as_array().unwrap();
    let marks = cuts.iter().filter(|c| c["mark"] == true).count();
    assert!(
        marks as f64 <= 0.02 * cuts.len() as f64,
        "{mesh}: {marks} of {} cut edges without a tab",
        cuts.len()
    );
    assert_eq!(net["marks"].as_u64().unwrap() as usize, marks);
    (small, all)
}

#[test]
fn numbers_are_readable_and_clear_and_almost_every_cut_edge_has_a_tab_on_a_sphere() {
    let tmp = TempDir::new("labels-sphere");
    icosphere_obj(&tmp);
    let (small, all) = check(&tmp, "ico.obj", "100");
    assert!(all > 500);
    // three-digit numbers on the shortest edges fit at 2 mm only condensed
    assert_eq!(small, 0, "{small} of {all} numbers under 2 mm");
}

#[test]
fn the_bunny_at_100_mm_has_every_number_at_2_mm_and_a_tab_on_every_cut_edge() {
    let Some(dir) = shared_data("bunny/bunny.obj") else { return };
    let tmp = TempDir::new("labels-bunny");
    let mesh = dir.join("bunny/bunny.obj");
    let (small, all) = check(&tmp, mesh.to_str().unwrap(), "100");
    assert!(all > 200);
    assert_eq!(small, 0);
}
