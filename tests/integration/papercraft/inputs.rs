//! Inputs users have (issue 17, item 5): a quad mesh whose naive split is non-manifold, a mesh finer than
//! its print size allows with no budget, and an error bound checked on the written mesh.

use super::common::run;
use crate::util::{TempDir, shared_data};
use std::collections::HashMap;

/// A cube of quads whose top is split into two quads by a raised vertex of valence 2, so that a fan from
/// each quad's first corner gives both quads the same diagonal (an edge of four faces).
const SPLIT_CUBE: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\nv 0.5 0.5 1.1\n\
    f 1 4 3 2\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\nf 5 6 7 9\nf 5 9 7 8\n";

#[test]
fn a_quad_mesh_unfolds_with_every_edge_on_two_faces() {
    let tmp = TempDir::new("papercraft-quads");
    std::fs::write(tmp.join("quads.obj"), SPLIT_CUBE).unwrap();
    let (_, t, _, _) = run(&tmp, &["papercraft", "quads.obj", "--size-mm", "60", "--json", "-o", "nets"]);
    assert_eq!(t.len(), 14);
    let mut edges: HashMap<(u32, u32), usize> = HashMap::new();
    for f in &t {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            *edges.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    assert!(edges.values().all(|&c| c == 2), "{edges:?}");
}

/// A bumpy torus of `nu × nv × 2` faces, 100 mm across, as OBJ text.
fn torus(nu: usize, nv: usize) -> String {
    let mut obj = String::new();
    for i in 0..nu {
        let u = std::f64::consts::TAU * i as f64 / nu as f64;
        for j in 0..nv {
            let v = std::f64::consts::TAU * j as f64 / nv as f64;
            let r = 15.0 * (1.0 + 0.08 * (7.0 * u).sin() * (5.0 * v).sin());
            let (x, y) = ((35.0 + r * v.cos()) * u.cos(), (35.0 + r * v.cos()) * u.sin());
            obj += &format!("v {x} {y} {}\n", r * v.sin());
        }
    }
    for i in 0..nu {
        for j in 0..nv {
            let [a, b] = [i * nv + j, (i + 1) % nu * nv + j].map(|x| x + 1);
            let [c, d] = [(i + 1) % nu * nv + (j + 1) % nv, i * nv + (j + 1) % nv].map(|x| x + 1);
            obj += &format!("f {a} {b} {c}\nf {a} {c} {d}\n");
        }
    }
    obj
}

#[test]
fn a_mesh_finer_than_its_print_size_is_simplified_to_a_buildable_budget() {
    let tmp = TempDir::new("papercraft-auto");
    std::fs::write(tmp.join("torus.obj"), torus(120, 100)).unwrap();
    let (_, t, report, stderr) = run(&tmp, &["papercraft", "torus.obj", "--json", "-o", "nets"]);
    let auto = report["papercraft"]["auto_faces"].as_u64().expect("an automatic budget") as usize;
    assert!((100..=2000).contains(&auto), "{auto}");
    assert!(t.len() <= auto && t.len() < 24_000, "{} faces for a budget of {auto}", t.len());
    assert!(
        stderr.contains("note: torus.obj has 24000 faces") && stderr.contains(&format!("{auto} faces")),
        "{stderr}"
    );
    // A given budget wins (without a minimum feature, which would remove the faces under 3 mm).
    let args = ["papercraft", "torus.obj", "--faces", "3000", "--min-feature-mm", "0", "--json", "-o", "b"];
    let (_, t, report, _) = run(&tmp, &args);
    assert!(report["papercraft"]["auto_faces"].is_null() && t.len() <= 3000 && t.len() > 2000);
}

#[test]
fn the_error_bound_holds_for_the_measured_hausdorff_distance() {
    let Some(data) = shared_data("the_error_bound_holds_for_the_measured_hausdorff_distance") else { return };
    let tmp = TempDir::new("papercraft-bound");
    let bunny = data.join("bunny/bunny.obj");
    let args = ["papercraft", bunny.to_str().unwrap(), "--size-mm", "100", "--max-error-mm", "0.5", "--json"];
    let (p, t, report, _) = run(&tmp, &[&args[..], &["-o", "nets"]].concat());
    let reported = report["papercraft"]["hausdorff"]["symmetric"].as_f64().unwrap();
    assert!(reported <= 0.5, "reported {reported} mm");
    // Measured again on the written mesh (mm) against the input at the same scale.
    let (mesh, _) = hollowface::io::obj::load_obj(&bunny).unwrap();
    let scale = report["papercraft"]["scale"].as_f64().unwrap();
    let input: Vec<[f64; 3]> = mesh.positions().iter().map(|v| [v.x, v.y, v.z].map(|c| c * scale)).collect();
    assert!(t.len() < mesh.triangle_count(), "simplified");
    let h = hollowface::simplify::hausdorff((&input, mesh.triangles()), (&p, &t), 200_000);
    assert!(h.symmetric <= 0.5 + 1e-6, "measured {} mm", h.symmetric);
}
