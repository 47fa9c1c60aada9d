//! Shared papercraft test helpers: generated meshes and checkers independent of the code that placed the
//! nets (geo polygon intersections, refolding in 3-D, SVG parsing).
#![allow(dead_code)]

use geo::{Area, BooleanOps, LineString, Polygon};
use hollowface::papercraft::{Net, NetOptions, NetReport};
use rstar::primitives::{GeomWithData, Rectangle};
use rstar::{AABB, RTree};
use std::collections::{HashMap, HashSet};

pub type Mesh = (Vec<[f64; 3]>, Vec<[u32; 3]>);

/// A line segment on a page, mm.
pub type Segment = ([f64; 2], [f64; 2]);

/// The z of `(a − o) × (b − o)`: positive when `b` lies to the left of `o → a`.
pub fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Two segments cross properly (each one's ends strictly on both sides of the other).
pub fn segments_cross(p: Segment, q: Segment) -> bool {
    let (d1, d2) = (cross(q.0, q.1, p.0), cross(q.0, q.1, p.1));
    let (d3, d4) = (cross(p.0, p.1, q.0), cross(p.0, p.1, q.1));
    d1 * d2 < 0.0 && d3 * d4 < 0.0
}

/// A mesh of the shared test data (`relative` below `../shared/data`), scaled to `height` mm tall if
/// given; `None` (with a printed reason) when the data is absent.
pub fn load(relative: &str, height: Option<f64>) -> Option<Mesh> {
    let dir = super::super::util::shared_data(relative)?;
    let (mesh, _) = hollowface::io::obj::load_obj(&dir.join(relative)).expect("the OBJ reads");
    let mut p: Vec<[f64; 3]> = mesh.positions().iter().map(|v| [v.x, v.y, v.z]).collect();
    if let Some(h) = height {
        let lo = p.iter().map(|v| v[1]).fold(f64::INFINITY, f64::min);
        let hi = p.iter().map(|v| v[1]).fold(f64::NEG_INFINITY, f64::max);
        let s = h / (hi - lo);
        p.iter_mut().for_each(|v| *v = v.map(|c| c * s));
    }
    Some((p, mesh.triangles().to_vec()))
}

pub fn cube(s: f64) -> Mesh {
    let p = vec![
        [0.0, 0.0, 0.0],
        [s, 0.0, 0.0],
        [s, s, 0.0],
        [0.0, s, 0.0],
        [0.0, 0.0, s],
        [s, 0.0, s],
        [s, s, s],
        [0.0, s, s],
    ];
    // outward CCW
    let f = vec![
        [0, 2, 1],
        [0, 3, 2],
        [4, 5, 6],
        [4, 6, 7],
        [0, 1, 5],
        [0, 5, 4],
        [1, 2, 6],
        [1, 6, 5],
        [2, 3, 7],
        [2, 7, 6],
        [3, 0, 4],
        [3, 4, 7],
    ];
    (p, f)
}

/// Open mesh: a bumpy height field, `n x n` quads.
pub fn bumpy_grid(n: usize, size: f64) -> Mesh {
    let mut p = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (i as f64 / n as f64, j as f64 / n as f64);
            let z = 6.0 * (x * 7.0).sin() * (y * 5.0).cos();
            p.push([x * size, y * size, z]);
        }
    }
    let mut f = Vec::new();
    let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    for j in 0..n {
        for i in 0..n {
            f.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            f.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    (p, f)
}

/// Icosphere (outward CCW) with `sub` subdivisions.
pub fn icosphere(sub: usize, r: f64) -> Mesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut p: Vec<[f64; 3]> = vec![
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ];
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..sub {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
        let mut nf = Vec::new();
        for t in &f {
            let mut m = [0u32; 3];
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let key = (a.min(b), a.max(b));
                m[k] = *mid.entry(key).or_insert_with(|| {
                    let (pa, pb) = (p[a as usize], p[b as usize]);
                    p.push([(pa[0] + pb[0]) / 2.0, (pa[1] + pb[1]) / 2.0, (pa[2] + pb[2]) / 2.0]);
                    (p.len() - 1) as u32
                });
            }
            nf.push([t[0], m[0], m[2]]);
            nf.push([t[1], m[1], m[0]]);
            nf.push([t[2], m[2], m[1]]);
            nf.push([m[0], m[1], m[2]]);
        }
        f = nf;
    }
    for q in &mut p {
        let l = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
        for c in q.iter_mut() {
            *c *= r / l;
        }
    }
    (p, f)
}

fn d3(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}
fn d2(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}
fn sub3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn unit3(a: [f64; 3]) -> [f64; 3] {
    let l = dot3(a, a).sqrt();
    [a[0] / l, a[1] / l, a[2] / l]
}
fn add3(a: [f64; 3], b: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] + b[0] * s, a[1] + b[1] * s, a[2] + b[2] * s]
}

/// Faces exactly once, lengths, orientation, fold-back.
pub fn check_geometry(mesh: &Mesh, net: &Net) {
    let (pos, tris) = mesh;
    let mut seen = vec![0usize; tris.len()];
    let size = pos.iter().fold(0.0f64, |m, p| m.max(p[0].abs()).max(p[1].abs()).max(p[2].abs()));
    for piece in &net.pieces {
        for f in &piece.faces {
            seen[f.source_face] += 1;
            let t = tris[f.source_face];
            for k in 0..3 {
                let l3 = d3(pos[t[k] as usize], pos[t[(k + 1) % 3] as usize]);
                let l2 = d2(f.corners[k], f.corners[(k + 1) % 3]);
                assert!((l3 - l2).abs() < 1e-6, "edge length {l2} vs {l3}");
            }
            let c = f.corners;
            let a2 = (c[1][0] - c[0][0]) * (c[2][1] - c[0][1]) - (c[1][1] - c[0][1]) * (c[2][0] - c[0][0]);
            assert!(a2 < 0.0, "face {} mirrored", f.source_face);
        }
        // fold back: rebuild 3-D from 2-D and the hinge angles
        let mut p3: Vec<Option<[[f64; 3]; 3]>> = vec![None; piece.faces.len()];
        let r = piece.faces[0].source_face;
        p3[0] = Some(tris[r].map(|v| pos[v as usize]));
        for h in &piece.hinges {
            let [pi, ci] = h.faces;
            let parent = p3[pi].expect("parent rebuilt before child");
            let pf = &piece.faces[pi];
            let cf = &piece.faces[ci];
            let tp = tris[pf.source_face];
            let tc = tris[cf.source_face];
            let [u, v] = h.vertices.map(|x| x as u32);
            let kp = |vv: u32| tp.iter().position(|&x| x == vv).unwrap();
            let kc = |vv: u32| tc.iter().position(|&x| x == vv).unwrap();
            let (pu, pv) = (parent[kp(u)], parent[kp(v)]);
            let pw = parent[3 - kp(u) - kp(v)];
            let n = unit3(cross3(sub3(parent[1], parent[0]), sub3(parent[2], parent[0])));
            let e3 = unit3(sub3(pv, pu));
            let q = sub3(pw, pu);
            let m = unit3(add3(q, e3, -dot3(q, e3)));
            let m = [-m[0], -m[1], -m[2]];
            // 2-D coordinates of the child's free corner
            let (u2, v2) = (cf.corners[kc(u)], cf.corners[kc(v)]);
            let kw = 3 - kc(u) - kc(v);
            let w2 = cf.corners[kw];
            let e2 = [(v2[0] - u2[0]) / d2(u2, v2), (v2[1] - u2[1]) / d2(u2, v2)];
            let dw = [w2[0] - u2[0], w2[1] - u2[1]];
            let x = e2[0] * dw[0] + e2[1] * dw[1];
            let hh = (e2[0] * dw[1] - e2[1] * dw[0]).abs();
            let phi = h.angle_deg.to_radians();
            let dir = add3([m[0] * phi.cos(), m[1] * phi.cos(), m[2] * phi.cos()], n, -phi.sin());
            let w3 = add3(add3(pu, e3, x), dir, hh);
            let mut c = [[0.0; 3]; 3];
            c[kc(u)] = pu;
            c[kc(v)] = pv;
            c[kw] = w3;
            p3[ci] = Some(c);
        }
        // compare with the mesh after the rigid placement of the root face
        for (j, f) in piece.faces.iter().enumerate() {
            let c = p3[j].expect("every face reached by hinges");
            let t = tris[f.source_face];
            for k in 0..3 {
                let err = d3(c[k], pos[t[k] as usize]);
                assert!(err < 1e-6 * size.max(1.0), "fold-back error {err} face {}", f.source_face);
            }
        }
    }
    assert!(seen.iter().all(|&c| c == 1), "every input face exactly once");
}

fn poly(p: &[[f64; 2]]) -> Polygon<f64> {
    let mut v: Vec<(f64, f64)> = p.iter().map(|q| (q[0], q[1])).collect();
    v.push(v[0]);
    Polygon::new(LineString::from(v), vec![])
}

/// Independent overlap check with geo's boolean ops: returns the number of
/// polygon pairs (faces and tabs) on a page intersecting by more than 0.01 mm².
pub fn geo_overlaps(net: &Net) -> usize {
    let mut bad = 0;
    for page in 0..net.pages {
        let mut polys: Vec<Vec<[f64; 2]>> = Vec::new();
        for p in net.pieces.iter().filter(|p| p.page == page) {
            for f in &p.faces {
                polys.push(f.corners.to_vec());
            }
        }
        for ce in &net.cut_edges {
            if let (Some(s), Some(t)) = (ce.tab_side, &ce.tab)
                && net.pieces[ce.sides[s].piece].page == page
            {
                polys.push(t.polygon.clone());
            }
        }
        let gp: Vec<Polygon<f64>> = polys.iter().map(|p| poly(p)).collect();
        let items: Vec<GeomWithData<Rectangle<[f64; 2]>, usize>> = polys
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
                for q in p {
                    lo = [lo[0].min(q[0]), lo[1].min(q[1])];
                    hi = [hi[0].max(q[0]), hi[1].max(q[1])];
                }
                GeomWithData::new(Rectangle::from_corners(lo, hi), i)
            })
            .collect();
        let tree = RTree::bulk_load(items.clone());
        for it in &items {
            let env = AABB::from_corners(it.geom().lower(), it.geom().upper());
            for other in tree.locate_in_envelope_intersecting(&env) {
                let (i, j) = (it.data, other.data);
                if j <= i {
                    continue;
                }
                let a = gp[i].intersection(&gp[j]).unsigned_area();
                if a > 0.01 {
                    bad += 1;
                }
            }
        }
    }
    bad
}

fn in_tri(p: [f64; 2], t: &[[f64; 2]; 3], tol: f64) -> bool {
    let s = |a: [f64; 2], b: [f64; 2]| (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
    let (d0, d1, d2) = (s(t[0], t[1]), s(t[1], t[2]), s(t[2], t[0]));
    (d0 <= tol && d1 <= tol && d2 <= tol) || (d0 >= -tol && d1 >= -tol && d2 >= -tol)
}

/// Cut edges, tabs/marks, labels, folds and bounds.
pub fn check_annotations(mesh: &Mesh, net: &Net, rep: &NetReport) {
    let (pos, tris) = mesh;
    let o: &NetOptions = &net.options;
    let inside = |p: [f64; 2]| {
        p[0] >= o.margin_mm - 1e-6
            && p[1] >= o.margin_mm - 1e-6
            && p[0] <= o.page_mm[0] - o.margin_mm + 1e-6
            && p[1] <= o.page_mm[1] - o.margin_mm + 1e-6
    };
    // every interior mesh edge is a hinge or a cut edge, exactly once
    let mut count: HashMap<(usize, usize), usize> = HashMap::new();
    for t in tris {
        for k in 0..3 {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
            *count.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    let mut used: HashSet<(usize, usize)> = HashSet::new();
    for p in &net.pieces {
        for h in &p.hinges {
            let [a, b] = h.vertices;
            assert!(used.insert((a.min(b), a.max(b))), "edge used twice");
        }
    }
    let (mut tabs, mut marks) = (0, 0);
    let mut numbers = HashSet::new();
    for ce in &net.cut_edges {
        let [a, b] = ce.vertices;
        assert!(used.insert((a.min(b), a.max(b))), "cut edge also a hinge / twice");
        assert!(numbers.insert(ce.number));
        match (&ce.tab, ce.mark) {
            (Some(t), false) => {
                tabs += 1;
                assert!(ce.tab_side.is_some());
                assert!(t.height_mm > 0.0 && t.height_mm <= o.tab_mm + 1e-9);
                assert!(t.polygon.iter().all(|&q| inside(q)), "tab outside printable area");
                let s = &ce.sides[ce.tab_side.unwrap()];
                assert!(d2(t.polygon[0], s.a) < 1e-9 && d2(t.polygon[1], s.b) < 1e-9, "tab sits on its edge");
            }
            (None, true) => {
                marks += 1;
                assert!(ce.tab_side.is_none());
            }
            _ => panic!("cut edge {} needs exactly one tab or a mark", ce.number),
        }
        for (si, s) in ce.sides.iter().enumerate() {
            assert_eq!(s.label.number, ce.number);
            let face = &net.pieces[s.piece].faces[s.face];
            let t = tris[face.source_face];
            assert!(t.contains(&(a as u32)) && t.contains(&(b as u32)), "side face holds the edge");
            // on its side's tab, or inside its face
            let reach = if s.label.on_tab {
                assert_eq!(ce.tab_side, Some(si), "a number on a tab is on its own side's tab");
                let tab = ce.tab.as_ref().expect("a number on a tab has a tab");
                assert!(point_in(s.label.pos, &tab.polygon), "number {} inside its tab", ce.number);
                tab.height_mm
            } else {
                assert!(in_tri(s.label.pos, &face.corners, 1e-9), "label inside its face");
                s.label.size + 0.3
            };
            let l3 = d3(pos[a], pos[b]);
            assert!((d2(s.a, s.b) - l3).abs() < 1e-6);
            let hs = 0.5 * s.label.size;
            for d in [[-hs, -hs], [hs, hs], [hs, -hs], [-hs, hs]] {
                assert!(inside([s.label.pos[0] + d[0], s.label.pos[1] + d[1]]), "label outside");
            }
            // near its edge: within one text height (and the clearance) of the edge line, or on its tab,
            // between its ends
            let l = d2(s.a, s.b);
            let e = [(s.b[0] - s.a[0]) / l, (s.b[1] - s.a[1]) / l];
            let q = [s.label.pos[0] - s.a[0], s.label.pos[1] - s.a[1]];
            let along = q[0] * e[0] + q[1] * e[1];
            let off = (q[0] * e[1] - q[1] * e[0]).abs();
            assert!(off <= reach + 1e-9, "label {} too far from its edge", ce.number);
            assert!(along > 0.0 && along < l, "label beside its edge");
            assert!(s.label.size > 0.0 && s.label.size <= o.label_mm + 1e-12);
        }
    }
    for ((a, b), c) in &count {
        if *c == 2 {
            assert!(used.contains(&(*a, *b)), "interior edge {a}-{b} neither hinge nor cut");
        }
    }
    for p in &net.pieces {
        for f in &p.faces {
            assert!(f.corners.iter().all(|&q| inside(q)), "face outside printable area");
        }
    }
    assert_eq!(rep.tabs, tabs);
    assert_eq!(rep.marks, marks);
    assert_eq!(rep.cut_edges, net.cut_edges.len());
    assert_eq!(rep.pieces, net.pieces.len());
    assert_eq!(rep.overlaps, 0, "self-check overlaps");
    assert_eq!(rep.out_of_bounds, 0);
    // folds: exactly the hinges sharper than the threshold, with the right kind
    let sharp: usize = net
        .pieces
        .iter()
        .flat_map(|p| p.hinges.iter())
        .filter(|h| h.angle_deg.abs() >= o.fold_threshold_deg)
        .count();
    assert_eq!(net.folds.len(), sharp);
    assert_eq!(rep.folds_drawn, sharp);
    for f in &net.folds {
        assert!(f.angle_deg >= o.fold_threshold_deg);
        assert!(inside(f.a) && inside(f.b));
    }
}

/// SVG well-formedness and agreement with the net.
pub fn check_svg(net: &Net, page: usize, svg: &str) {
    let doc = roxmltree::Document::parse(svg).expect("SVG is well-formed XML");
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg");
    let o = &net.options;
    let fmt = |v: f64| {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    };
    assert_eq!(root.attribute("width"), Some(format!("{}mm", fmt(o.page_mm[0])).as_str()));
    assert_eq!(root.attribute("height"), Some(format!("{}mm", fmt(o.page_mm[1])).as_str()));
    assert_eq!(
        root.attribute("viewBox"),
        Some(format!("0 0 {} {}", fmt(o.page_mm[0]), fmt(o.page_mm[1])).as_str())
    );
    let group = |id: &str| {
        root.descendants()
            .find(|n| n.attribute("id") == Some(id))
            .unwrap_or_else(|| panic!("group {id} missing"))
    };
    let faces_on_page: usize = net.pieces.iter().filter(|p| p.page == page).map(|p| p.faces.len()).sum();
    assert_eq!(group("faces").children().filter(|n| n.is_element()).count(), faces_on_page);
    // untextured faces: polygon points equal the net's corners (SVG keeps 4 decimals)
    let corners: Vec<[f64; 2]> = net
        .pieces
        .iter()
        .filter(|p| p.page == page)
        .flat_map(|p| p.faces.iter().flat_map(|f| f.corners))
        .collect();
    let svg_pts: Vec<[f64; 2]> = group("faces")
        .children()
        .filter(|n| n.has_tag_name("polygon"))
        .flat_map(|n| {
            n.attribute("points")
                .unwrap()
                .split(' ')
                .map(|xy| {
                    let (x, y) = xy.split_once(',').unwrap();
                    [x.parse::<f64>().unwrap(), y.parse::<f64>().unwrap()]
                })
                .collect::<Vec<_>>()
        })
        .collect();
    assert_eq!(svg_pts.len(), corners.len());
    for (a, b) in svg_pts.iter().zip(&corners) {
        assert!(d2(*a, *b) < 1e-4, "SVG face point {a:?} vs net {b:?}");
    }
    let mut want: Vec<usize> = Vec::new();
    let mut tabs = 0;
    for ce in &net.cut_edges {
        for (i, s) in ce.sides.iter().enumerate() {
            if net.pieces[s.piece].page == page {
                want.push(ce.number);
                if ce.tab_side == Some(i) {
                    tabs += 1;
                }
            }
        }
    }
    let mut got: Vec<usize> = group("labels")
        .children()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| n.text().unwrap().trim().parse().unwrap())
        .collect();
    want.sort_unstable();
    got.sort_unstable();
    assert_eq!(got, want, "label numbers agree");
    // A number that reads as another one upside down (6 and 9, 16 and 91) is underlined; none else is.
    let turns = |n: &usize| {
        let s = n.to_string();
        let t: String = s
            .chars()
            .rev()
            .map(|c| match c {
                '6' => '9',
                '9' => '6',
                c => c,
            })
            .collect();
        s.chars().all(|c| "01689".contains(c)) && t != s && !t.starts_with('0')
    };
    let underlined = group("underlines").children().filter(|n| n.has_tag_name("line")).count();
    assert_eq!(underlined, want.iter().filter(|n| turns(n)).count(), "underlined labels");
    assert_eq!(group("tabs").children().filter(|n| n.is_element()).count(), tabs);
    let folds =
        |kind| net.folds.iter().filter(|f| net.pieces[f.piece].page == page && f.kind == kind).count();
    assert_eq!(
        group("fold-mountain").children().filter(|n| n.is_element()).count(),
        folds(hollowface::papercraft::FoldKind::Mountain)
    );
    assert_eq!(
        group("fold-valley").children().filter(|n| n.is_element()).count(),
        folds(hollowface::papercraft::FoldKind::Valley)
    );
    let polys: Vec<Vec<[f64; 2]>> = net
        .pieces
        .iter()
        .filter(|p| p.page == page)
        .flat_map(|p| p.faces.iter().map(|f| f.corners.to_vec()))
        .chain(net.cut_edges.iter().filter_map(|ce| {
            let side = &ce.sides[ce.tab_side?];
            (net.pieces[side.piece].page == page).then(|| ce.tab.as_ref().unwrap().polygon.clone())
        }))
        .collect();
    check_cut_layer(&polys, &doc);
    for id in ["print", "cut", "fold-mountain", "fold-valley", "score-tabs"] {
        assert_eq!(
            group(id).attribute(("http://www.inkscape.org/namespaces/inkscape", "groupmode")),
            Some("layer")
        );
    }
}

fn point_in(p: [f64; 2], poly: &[[f64; 2]]) -> bool {
    let mut inside = false;
    for (i, a) in poly.iter().enumerate() {
        let b = poly[(i + 1) % poly.len()];
        if (a[1] > p[1]) != (b[1] > p[1]) && p[0] < a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]) {
            inside = !inside;
        }
    }
    inside
}

fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let t = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy).max(1e-300)).clamp(0.0, 1.0);
    d2(p, [a[0] + t * dx, a[1] + t * dy])
}

/// The closed loops of an SVG path's `d` as this project writes it (`M x,y L x,y … Z`, one per loop).
pub fn path_loops(d: &str) -> Vec<Vec<[f64; 2]>> {
    d.split('M')
        .filter(|s| !s.trim().is_empty())
        .map(|sub| {
            sub.trim()
                .trim_end_matches('Z')
                .split('L')
                .map(|xy| {
                    let (x, y) = xy.trim().split_once(',').unwrap();
                    [x.parse().unwrap(), y.parse().unwrap()]
                })
                .collect()
        })
        .collect()
}

/// The cut layer, read from the SVG, against the faces and tabs (`polys`): every cut segment has paper on
/// exactly one side (it lies on the outline of faces plus tabs, never across or inside a piece, never in the
/// void), and every stretch of that outline lies on a cut segment. Only cut lines are solid.
pub fn check_cut_layer(polys: &[Vec<[f64; 2]>], doc: &roxmltree::Document) {
    let cut = doc.descendants().find(|n| n.attribute("id") == Some("cut")).expect("a cut layer");
    let mut segments = Vec::new();
    for path in cut.children().filter(|n| n.has_tag_name("path")) {
        for pts in path_loops(path.attribute("d").unwrap()) {
            for (i, &a) in pts.iter().enumerate() {
                segments.push((a, pts[(i + 1) % pts.len()]));
            }
        }
    }
    let paper = |p: [f64; 2]| polys.iter().any(|q| point_in(p, q));
    let eps = 2e-3;
    // The point at `t` along a → b, and whether there is paper to its left and to its right.
    let sides = |a: [f64; 2], b: [f64; 2], t: f64| {
        let len = d2(a, b);
        let m = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
        let n = [-(b[1] - a[1]) / len * eps, (b[0] - a[0]) / len * eps];
        (m, paper([m[0] + n[0], m[1] + n[1]]), paper([m[0] - n[0], m[1] - n[1]]))
    };
    let on_outline = |a: [f64; 2], b: [f64; 2], t: f64| {
        let (m, left, right) = sides(a, b, t);
        (m, left != right)
    };
    for &(a, b) in segments.iter().filter(|(a, b)| d2(*a, *b) > 1e-4) {
        let (m, left, right) = sides(a, b, 0.5);
        assert!(left || right, "the cut segment through {m:?} runs through the void");
        // Paper on both sides only along a slit: another cut segment runs beside this one, closer than the probe.
        let slit = segments.iter().any(|&(c, d)| (c, d) != (a, b) && segment_distance(m, c, d) < 1.01 * eps);
        assert!(left != right || slit, "the cut segment {a:?} {b:?} through {m:?} cuts across a piece");
    }
    for q in polys {
        for (i, &a) in q.iter().enumerate() {
            let b = q[(i + 1) % q.len()];
            if d2(a, b) < 1e-2 {
                continue;
            }
            for t in [0.25, 0.5, 0.75] {
                let (m, outline) = on_outline(a, b, t);
                if outline {
                    let covered = segments.iter().any(|&(c, d)| segment_distance(m, c, d) < 1e-3);
                    assert!(covered, "the outline at {m:?} (an edge of {q:?}) has no cut line");
                }
            }
        }
    }
    for g in doc.descendants().filter(|n| n.attribute("stroke").is_some_and(|s| s != "none")) {
        let solid = g.attribute("stroke-dasharray").is_none();
        let in_print = g.ancestors().any(|n| matches!(n.attribute("id"), Some("print" | "regmark")));
        assert!(!solid || in_print || g.attribute("id") == Some("cut"), "a solid line outside the cut layer");
    }
}

pub fn check_all(mesh: &Mesh, opts: &NetOptions) -> (Net, NetReport) {
    let (net, rep) = hollowface::papercraft::unfold(&mesh.0, &mesh.1, None, opts).expect("unfolds");
    check_geometry(mesh, &net);
    check_annotations(mesh, &net, &rep);
    assert_eq!(geo_overlaps(&net), 0, "geo finds overlaps");
    for p in 0..net.pages {
        check_svg(&net, p, &hollowface::io::net_svg::page_svg(&net, p, None, "test", false));
    }
    (net, rep)
}

/// The segments of the SVG layer `id`: its paths' closed loops (`M x,y L x,y … Z`) and its lines.
pub fn svg_segments(doc: &roxmltree::Document, id: &str) -> Vec<Segment> {
    let layer = doc.descendants().find(|n| n.attribute("id") == Some(id)).expect("the layer");
    let num = |n: &roxmltree::Node, a: &str| n.attribute(a).unwrap().parse::<f64>().unwrap();
    let mut segments = Vec::new();
    for n in layer.children().filter(|n| n.is_element()) {
        if n.has_tag_name("line") {
            segments.push(([num(&n, "x1"), num(&n, "y1")], [num(&n, "x2"), num(&n, "y2")]));
            continue;
        }
        for pts in path_loops(n.attribute("d").unwrap()) {
            segments.extend((0..pts.len()).map(|i| (pts[i], pts[(i + 1) % pts.len()])));
        }
    }
    segments
}

/// The written net's mesh (mm), the command's report and its standard error, after a successful run.
pub fn run(
    tmp: &crate::util::TempDir,
    args: &[&str],
) -> (Vec<[f64; 3]>, Vec<[u32; 3]>, serde_json::Value, String) {
    let out = crate::util::hollowface(tmp.path(), args);
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(out.status.success(), "{stderr}");
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let dir = args[args.iter().position(|a| *a == "-o").unwrap() + 1];
    let net: serde_json::Value =
        serde_json::from_slice(&std::fs::read(tmp.join(dir).join("net.json")).unwrap()).unwrap();
    let p = net["mesh"]["positions"].as_array().unwrap().iter();
    let p = p.map(|v| [0, 1, 2].map(|k| v[k].as_f64().unwrap())).collect();
    let t = net["mesh"]["triangles"].as_array().unwrap().iter();
    let t = t.map(|v| [0, 1, 2].map(|k| v[k].as_u64().unwrap() as u32)).collect();
    (p, t, report, stderr)
}
