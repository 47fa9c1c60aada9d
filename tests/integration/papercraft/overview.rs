//! Piece ids and the overview page, read back from the written files: every piece's id once on the net
//! pages, inside its piece (its faces from `net.json`), clear of the cut lines and of every edge number read
//! from the SVG, at least 2 mm tall (and clear of the drawn folds unless `net.json` says it is `cramped`; one that found no
//! room at all, on a piece of a few small faces, is counted);
//! `overview.svg` at the paper's size, with every id; the PDF one page longer than the SVG pages.

use super::common::{cross, icosphere, load, path_loops, segments_cross};
use crate::util::{TempDir, hollowface};
use hollowface::papercraft::piece_ids::id_advance;

type Seg = ([f64; 2], [f64; 2]);

/// Writes `mesh` as an OBJ file named `name` in `tmp`.
fn write_obj(tmp: &TempDir, name: &str, (p, t): &(Vec<[f64; 3]>, Vec<[u32; 3]>)) {
    let mut s = String::new();
    for v in p {
        s += &format!("v {} {} {}\n", v[0], v[1], v[2]);
    }
    for f in t {
        s += &format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1);
    }
    std::fs::write(tmp.join(name), s).unwrap();
}

/// A text element's centre (its capitals 0.72 em tall above the baseline `y`, centred on `x`), size and
/// rotation (from `rotate(a x y)`, 0 without a transform).
fn placed(n: &roxmltree::Node) -> ([f64; 2], f64, f64) {
    let num = |a: &str| n.attribute(a).unwrap().parse::<f64>().unwrap();
    let rot = n
        .attribute("transform")
        .map_or(0.0, |t| t.trim_start_matches("rotate(").split([' ', ')']).next().unwrap().parse().unwrap());
    ([num("x"), num("y") - 0.36 * num("font-size")], num("font-size"), rot)
}

/// The corners of a box of `half` extents centred at `c`, turned by `deg` clockwise (y down).
fn corners(c: [f64; 2], half: [f64; 2], deg: f64) -> [[f64; 2]; 4] {
    let (s, co) = deg.to_radians().sin_cos();
    [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]].map(|[x, y]| {
        let (dx, dy) = (x * half[0], y * half[1]);
        [c[0] + co * dx - s * dy, c[1] + s * dx + co * dy]
    })
}

fn inside_convex(p: [f64; 2], poly: &[[f64; 2]]) -> bool {
    let s: Vec<f64> = (0..poly.len()).map(|k| cross(poly[k], poly[(k + 1) % poly.len()], p)).collect();
    s.iter().all(|&v| v >= -1e-9) || s.iter().all(|&v| v <= 1e-9)
}

/// Two convex quadrilaterals overlap: an edge crosses another, or a corner lies inside the other.
fn boxes_overlap(a: &[[f64; 2]; 4], b: &[[f64; 2]; 4]) -> bool {
    let edges = |q: &[[f64; 2]; 4]| (0..4).map(|k| (q[k], q[(k + 1) % 4])).collect::<Vec<_>>();
    edges(a).iter().any(|&e| edges(b).iter().any(|&f| segments_cross(e, f)))
        || a.iter().any(|&p| inside_convex(p, b))
        || b.iter().any(|&p| inside_convex(p, a))
}

/// The box an upper-case id's capitals cover: Helvetica-Bold's advance widths, 0.72 em tall.
fn id_ink(text: &str, c: [f64; 2], size: f64, deg: f64) -> [[f64; 2]; 4] {
    corners(c, [0.5 * id_advance(text) * size, 0.36 * size], deg)
}

/// Runs the papercraft of `obj` and checks the ids on its pages and its overview; returns the pieces and
/// how many ids are cramped (over fold lines) and how many found no room at all.
fn check_ids(tmp: &TempDir, obj: &str, paper: &str, size_mm: &str) -> (usize, usize, usize) {
    let out =
        hollowface(tmp.path(), &["papercraft", obj, "--paper", paper, "--size-mm", size_mm, "-o", "nets"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let net: serde_json::Value =
        serde_json::from_slice(&std::fs::read(tmp.join("nets/net.json")).unwrap()).unwrap();
    let pieces = net["net"]["pieces"].as_array().unwrap();
    let page_count = net["net"]["pages"].as_u64().unwrap() as usize;
    let mut seen = vec![0usize; pieces.len()];
    let (mut cramped, mut no_room) = (0, 0);
    for page in 0..page_count {
        let svg = std::fs::read_to_string(tmp.join(&format!("nets/page-{:02}.svg", page + 1))).unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap();
        let group = |id: &str| doc.descendants().find(|n| n.attribute("id") == Some(id)).unwrap();
        let labels: Vec<[[f64; 2]; 4]> = group("labels")
            .children()
            .filter(|n| n.has_tag_name("text"))
            .map(|n| {
                let (c, size, deg) = placed(&n);
                let digits = n.text().unwrap().trim().len() as f64;
                corners(c, [0.5 * 0.556 * digits * size, 0.36 * size], deg)
            })
            .collect();
        let mut cuts: Vec<(usize, Seg)> = Vec::new();
        for path in group("cut").children().filter(|n| n.has_tag_name("path")) {
            let piece: usize = path.attribute("data-piece").unwrap().parse().unwrap();
            for lp in path_loops(path.attribute("d").unwrap()) {
                cuts.extend((0..lp.len()).map(|k| (piece, (lp[k], lp[(k + 1) % lp.len()]))));
            }
        }
        let folds: Vec<Seg> = ["fold-mountain", "fold-valley"]
            .iter()
            .flat_map(|id| group(id).children().filter(|n| n.has_tag_name("line")).collect::<Vec<_>>())
            .map(|n| {
                let v = |a: &str| n.attribute(a).unwrap().parse::<f64>().unwrap();
                ([v("x1"), v("y1")], [v("x2"), v("y2")])
            })
            .collect();
        for t in group("piece-ids").children().filter(|n| n.has_tag_name("text")) {
            let p: usize = t.attribute("data-piece").unwrap().parse().unwrap();
            let piece = &pieces[p];
            let text = t.text().unwrap().trim();
            assert_eq!(text, piece["id"]["text"].as_str().unwrap());
            assert_eq!(piece["page"].as_u64().unwrap() as usize, page, "{text} on its piece's page");
            seen[p] += 1;
            let (c, size, deg) = placed(&t);
            assert!(size >= 2.0 - 1e-9, "{obj}: id {text} is {size} mm tall");
            let ink = id_ink(text, c, size, deg);
            if piece["id"]["no_room"].as_bool().unwrap() {
                // A piece of a few small faces may hold no 2 mm id clear of its lines and numbers at all (such
                // pieces are to be merged into their neighbours, issue 17 item 4): counted, not checked.
                no_room += 1;
                continue;
            }
            // Inside the piece: every corner on one of its faces, and no cut line across the box.
            let faces: Vec<Vec<[f64; 2]>> = piece["faces"]
                .as_array()
                .unwrap()
                .iter()
                .map(|f| {
                    let k = &f["corners"];
                    (0..3).map(|i| [k[i][0].as_f64().unwrap(), k[i][1].as_f64().unwrap()]).collect()
                })
                .collect();
            for q in ink {
                assert!(
                    faces.iter().any(|f| inside_convex(q, f)),
                    "{obj}: id {text} leaves its piece at {q:?}"
                );
            }
            let edges: Vec<Seg> = (0..4).map(|k| (ink[k], ink[(k + 1) % 4])).collect();
            for (_, s) in &cuts {
                assert!(!edges.iter().any(|&e| segments_cross(e, *s)), "{obj}: id {text} crosses a cut line");
            }
            for l in &labels {
                assert!(!boxes_overlap(&ink, l), "{obj}: id {text} overlaps an edge number at {:?}", l[0]);
            }
            if piece["id"]["cramped"].as_bool().unwrap() {
                cramped += 1;
            } else {
                for f in &folds {
                    let crosses = edges.iter().any(|&e| segments_cross(e, *f));
                    assert!(!crosses && !inside_convex(f.0, &ink), "{obj}: id {text} crosses a fold line");
                }
            }
        }
    }
    assert!(seen.iter().all(|&n| n == 1), "{obj}: every id exactly once on the pages: {seen:?}");
    // The overview: the paper's size, every id at least once, on the page.
    let svg = std::fs::read_to_string(tmp.join("nets/overview.svg")).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let page1 = std::fs::read_to_string(tmp.join("nets/page-01.svg")).unwrap();
    let page1 = roxmltree::Document::parse(&page1).unwrap();
    for a in ["width", "height", "viewBox"] {
        assert_eq!(doc.root_element().attribute(a), page1.root_element().attribute(a));
    }
    let ids = doc.descendants().find(|n| n.attribute("id") == Some("piece-ids")).unwrap();
    let (w, h) = {
        let v: Vec<f64> =
            doc.root_element().attribute("viewBox").unwrap().split(' ').map(|x| x.parse().unwrap()).collect();
        (v[2], v[3])
    };
    let mut on_overview = vec![0usize; pieces.len()];
    for t in ids.children().filter(|n| n.has_tag_name("text")) {
        let p: usize = t.attribute("data-piece").unwrap().parse().unwrap();
        assert_eq!(t.text().unwrap().trim(), pieces[p]["id"]["text"].as_str().unwrap());
        let (c, size, _) = placed(&t);
        assert!(c[0] > 0.0 && c[0] < w && c[1] > 0.0 && c[1] < h && size >= 2.0);
        on_overview[p] += 1;
        // Where it goes: the drawing's nearest triangle under the id (the last one drawn, painter's order) is
        // one of its piece's.
        if t.attribute("data-occluded") == Some("false") {
            let view = format!("view-{}", t.attribute("data-view").unwrap());
            let g = doc.descendants().find(|n| n.attribute("id") == Some(view.as_str())).unwrap();
            let top = g
                .children()
                .filter(|n| n.has_tag_name("polygon"))
                .rfind(|n| {
                    let q: Vec<[f64; 2]> = n
                        .attribute("points")
                        .unwrap()
                        .split(' ')
                        .map(|xy| {
                            let (x, y) = xy.split_once(',').unwrap();
                            [x.parse().unwrap(), y.parse().unwrap()]
                        })
                        .collect();
                    inside_convex(c, &q)
                })
                .unwrap_or_else(|| panic!("{obj}: id {} off the drawing", t.text().unwrap()));
            assert_eq!(top.attribute("data-piece"), t.attribute("data-piece"), "{obj}: id off its piece");
        }
    }
    assert!(on_overview.iter().all(|&n| n >= 1), "{obj}: every id on the overview: {on_overview:?}");
    (pieces.len(), cramped, no_room)
}

#[test]
fn every_piece_id_sits_once_inside_its_piece_and_on_the_overview() {
    let tmp = TempDir::new("papercraft-ids");
    write_obj(&tmp, "ico.obj", &icosphere(2, 1.0));
    let (pieces, cramped, no_room) = check_ids(&tmp, "ico.obj", "a4", "100");
    assert_eq!((cramped, no_room), (0, 0), "{pieces} pieces");
    let cube = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
                f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";
    std::fs::write(tmp.join("cube.obj"), cube).unwrap();
    // Several pieces on several pages.
    let (pieces, cramped, no_room) = check_ids(&tmp, "cube.obj", "letter", "150");
    assert!(pieces > 1 && cramped + no_room == 0, "{pieces} pieces, {cramped} cramped");
    // Finely folded pieces: some ids lie over fold lines, still clear of the cut lines and the numbers.
    for (path, name) in [("papercraft/bunny500_mm.obj", "bunny500"), ("bunny/bunny.obj", "bunny")] {
        let Some(mesh) = load(path, None) else { continue };
        write_obj(&tmp, "mesh.obj", &mesh);
        let (pieces, cramped, no_room) = check_ids(&tmp, "mesh.obj", "a4", "100");
        println!("{name}: {pieces} pieces, {cramped} ids over fold lines, {no_room} with no room");
        assert!(no_room * 4 <= pieces, "{name}: {no_room} of {pieces} ids found no room");
    }
}
