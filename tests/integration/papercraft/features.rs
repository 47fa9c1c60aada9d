//! Buildable geometry (issue 17, item 4): no face altitude and no edge below the minimum feature at print
//! size, measured on the written net.json; the minimum set by --min-feature-mm; a mesh kept as given
//! reports where its thin faces are.

use super::common::{icosphere, run};
use crate::util::{TempDir, shared_data};

/// The smallest face altitude (twice the area over the longest edge) and the shortest edge, mm.
fn features(p: &[[f64; 3]], t: &[[u32; 3]]) -> (f64, f64) {
    let d = |a: [f64; 3], b: [f64; 3]| {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };
    t.iter().fold((f64::INFINITY, f64::INFINITY), |(h, e), f| {
        let [a, b, c] = f.map(|i| p[i as usize]);
        let (u, v) = ([0, 1, 2].map(|k| b[k] - a[k]), [0, 1, 2].map(|k| c[k] - a[k]));
        let n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
        let sides = [d(a, b), d(b, c), d(c, a)];
        let longest = sides.iter().cloned().fold(0.0, f64::max);
        let area2 = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        (h.min(area2 / longest), e.min(sides.iter().cloned().fold(f64::INFINITY, f64::min)))
    })
}

fn obj(p: &[[f64; 3]], t: &[[u32; 3]]) -> String {
    let mut s = String::new();
    for v in p {
        s += &format!("v {} {} {}\n", v[0], v[1], v[2]);
    }
    for f in t {
        s += &format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1);
    }
    s
}

/// An icosphere of radius 50 mm (320 faces of about 11 mm altitude) with three caps (a vertex 0.3 mm off
/// the middle of an edge, inside a face) and three needles (a vertex 0.2 mm from a corner): 332 faces whose
/// smallest altitude is well under a millimetre, on the same surface.
fn slivered_sphere() -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let (mut p, mut t) = icosphere(2, 50.0);
    for (face, cap) in [(0, true), (50, true), (100, true), (150, false), (200, false), (250, false)] {
        let [a, b, c] = t[face];
        let [pa, pb, pc] = [a, b, c].map(|i| p[i as usize]);
        let m = if cap {
            // 0.3 mm from the middle of a-b towards c
            let mid = [0, 1, 2].map(|k| (pa[k] + pb[k]) / 2.0);
            let to_c = [0, 1, 2].map(|k| pc[k] - mid[k]);
            let l = (to_c[0].powi(2) + to_c[1].powi(2) + to_c[2].powi(2)).sqrt();
            [0, 1, 2].map(|k| mid[k] + 0.3 * to_c[k] / l)
        } else {
            let centre = [0, 1, 2].map(|k| (pa[k] + pb[k] + pc[k]) / 3.0);
            let to = [0, 1, 2].map(|k| centre[k] - pa[k]);
            let l = (to[0].powi(2) + to[1].powi(2) + to[2].powi(2)).sqrt();
            [0, 1, 2].map(|k| pa[k] + 0.2 * to[k] / l)
        };
        p.push(m);
        let m = (p.len() - 1) as u32;
        t[face] = [a, b, m];
        t.extend([[b, c, m], [c, a, m]]);
    }
    (p, t)
}

#[test]
fn slivers_are_removed_to_the_minimum_feature_and_the_option_sets_it() {
    let tmp = TempDir::new("papercraft-slivers");
    let (p, t) = slivered_sphere();
    let (h, e) = features(&p, &t);
    assert!(h < 0.35 && e < 0.25, "the test mesh has slivers: {h} {e}");
    std::fs::write(tmp.join("sliver.obj"), obj(&p, &t)).unwrap();
    // A face budget at its face count: the sliver pass only.
    let (q, u, report, _) = run(&tmp, &["papercraft", "sliver.obj", "--faces", "332", "--json", "-o", "a"]);
    let (h, e) = features(&q, &u);
    assert!(h >= 3.0 && e >= 3.0, "altitude {h} mm, edge {e} mm");
    assert!(u.len() < 332 && u.len() >= 300, "{} faces", u.len());
    let f = &report["papercraft"]["features"];
    assert_eq!(f["faces_below"], 0);
    assert!((f["min_altitude_mm"].as_f64().unwrap() - h).abs() < 1e-9, "{f}");
    // The surface stays where it was (the slivers lie in the sphere's faces).
    assert!(report["papercraft"]["hausdorff"]["symmetric"].as_f64().unwrap() < 1.0, "{report}");
    // A larger minimum gives larger features (and fewer faces); 0 keeps the slivers.
    let (q, u2, _, _) = run(
        &tmp,
        &["papercraft", "sliver.obj", "--faces", "332", "--min-feature-mm", "12", "--json", "-o", "b"],
    );
    let (h, e) = features(&q, &u2);
    assert!(h >= 12.0 && e >= 12.0 && u2.len() < u.len(), "altitude {h} mm, edge {e} mm, {} faces", u2.len());
    let (q, u, report, _) = run(
        &tmp,
        &["papercraft", "sliver.obj", "--faces", "332", "--min-feature-mm", "0", "--json", "-o", "c"],
    );
    assert_eq!(u.len(), 332);
    assert!(features(&q, &u).0 < 0.35 && report["papercraft"]["simplify"].is_null());
}

#[test]
fn a_mesh_kept_as_given_reports_its_thin_faces_and_says_what_to_do() {
    let tmp = TempDir::new("papercraft-forced");
    let (p, t) = slivered_sphere();
    std::fs::write(tmp.join("sliver.obj"), obj(&p, &t)).unwrap();
    // Coarse for its 100 mm: no automatic budget, no simplification asked for, so the mesh is kept.
    let (q, u, report, stderr) = run(&tmp, &["papercraft", "sliver.obj", "--json", "-o", "nets"]);
    assert_eq!(u.len(), 332);
    let (h, e) = features(&q, &u);
    let f = &report["papercraft"]["features"];
    assert_eq!(f["kept_input"], true, "{f}");
    assert_eq!(f["faces_below"], 9, "{f}");
    assert!((f["min_altitude_mm"].as_f64().unwrap() - h).abs() < 1e-9, "{f}");
    assert!((f["min_edge_mm"].as_f64().unwrap() - e).abs() < 1e-9, "{f}");
    // Where: the thinnest face, by its index in the written mesh and its centre.
    let thinnest = f["thinnest_face"].as_u64().unwrap() as usize;
    let c = u[thinnest].map(|i| q[i as usize]);
    let (hc, _) = features(&q, &u[thinnest..=thinnest]);
    assert!((hc - h).abs() < 1e-9);
    for k in 0..3 {
        let at = f["thinnest_at_mm"][k].as_f64().unwrap();
        assert!((at - (c[0][k] + c[1][k] + c[2][k]) / 3.0).abs() < 1e-9, "{f}");
    }
    assert!(
        stderr.contains("warning: 9 faces of the net are thinner than the 3 mm minimum feature")
            && stderr.contains("--faces 332"),
        "{stderr}"
    );
    // Following the advice removes them.
    let (q, u, _, stderr) =
        run(&tmp, &["papercraft", "sliver.obj", "--faces", "332", "--json", "-o", "again"]);
    assert!(features(&q, &u).0 >= 3.0 && !stderr.contains("warning"), "{stderr}");
}

#[test]
fn a_model_too_small_for_the_automatic_floor_ends_with_fewer_larger_faces() {
    let tmp = TempDir::new("papercraft-small");
    let (p, t) = icosphere(3, 50.0);
    std::fs::write(tmp.join("ball.obj"), obj(&p, &t)).unwrap();
    // 12 mm across: 452 mm² hold fewer than the floor's 100 faces of 3 mm.
    let (q, u, report, _) = run(&tmp, &["papercraft", "ball.obj", "--size-mm", "12", "--json", "-o", "nets"]);
    assert_eq!(report["papercraft"]["auto_faces"], 100);
    assert!(u.len() < 100, "{} faces", u.len());
    let (h, e) = features(&q, &u);
    assert!(h >= 3.0 && e >= 3.0, "altitude {h} mm, edge {e} mm");
}

#[test]
fn the_bunny_at_100_mm_has_no_feature_under_3_mm() {
    let Some(data) = shared_data("the_bunny_at_100_mm_has_no_feature_under_3_mm") else { return };
    let tmp = TempDir::new("papercraft-bunny-features");
    let bunny = data.join("bunny/bunny.obj");
    let (q, u, report, _) =
        run(&tmp, &["papercraft", bunny.to_str().unwrap(), "--size-mm", "100", "--json", "-o", "nets"]);
    let (h, e) = features(&q, &u);
    assert!(h >= 3.0 && e >= 3.0, "altitude {h} mm, edge {e} mm");
    assert_eq!(report["papercraft"]["features"]["faces_below"], 0);
    assert_eq!(report["papercraft"]["net"]["overlaps"], 0);
}
