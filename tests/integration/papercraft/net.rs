use super::common::*;
use hollowface::io::net_svg::page_svg;
use hollowface::papercraft::{FoldKind, NetOptions, UnfoldError, unfold};

fn a4() -> NetOptions {
    NetOptions::default()
}

#[test]
fn cube_unfolds_with_mountain_folds() {
    let m = cube(40.0);
    let (net, rep) = check_all(&m, &a4());
    assert_eq!(rep.pieces, 1, "a cube unfolds into one piece");
    // the 6 flat diagonals are folded first (not drawn), then 5 of the 90° edges
    assert_eq!(net.folds.len(), 5);
}

#[test]
fn cube_folds_are_mountains() {
    let m = cube(40.0);
    let (net, rep) = check_all(&m, &a4());
    // 12 faces -> 11 hinges; the 6 diagonals are flat (not drawn)
    let hinges: usize = net.pieces.iter().map(|p| p.hinges.len()).sum();
    assert_eq!(hinges, 12 - rep.pieces);
    assert!(net.folds.iter().all(|f| f.kind == FoldKind::Mountain));
    assert!(net.folds.iter().all(|f| (f.angle_deg - 90.0).abs() < 1e-9));
    assert_eq!(rep.cut_edges, 18 - hinges);
    assert_eq!(rep.tabs + rep.marks, rep.cut_edges);
}

#[test]
fn open_bumpy_grid() {
    let m = bumpy_grid(14, 120.0);
    let (net, rep) = check_all(&m, &a4());
    assert!(net.boundary_edges == 4 * 14);
    assert!(rep.pieces >= 1);
    assert!(net.folds.iter().any(|f| f.kind == FoldKind::Valley));
    assert!(net.folds.iter().any(|f| f.kind == FoldKind::Mountain));
}

#[test]
fn mesh_with_holes() {
    let (p, mut f) = cube(30.0);
    f.remove(2);
    f.remove(2); // top face missing
    check_all(&(p, f), &a4());
    let (p, mut f) = icosphere(2, 45.0);
    for i in [7usize, 33, 100, 150, 151] {
        f.remove(i);
    }
    let (_, rep) = check_all(&(p, f), &a4());
    // a coarse sphere has narrow slits everywhere, which are opened (15 pieces measured)
    assert!(rep.pieces <= 17 && rep.marks == 0, "{rep:?}");
}

#[test]
fn generated_icosphere_small_pages() {
    let m = icosphere(2, 50.0);
    let opts = NetOptions { page_mm: [148.0, 210.0], margin_mm: 5.0, ..a4() };
    let (_, rep) = check_all(&m, &opts);
    assert!(rep.pages >= 2);
}

/// The shared meshes as given (no simplification): pieces and pages within a little of what was measured
/// (12, 12, 44 and 94 pieces: slits too narrow for a tab are opened, which costs pieces on fine smooth
/// meshes; the coarse sphere's 12 pieces take 3 pages, where 32 would fit on 2).
#[test]
fn reference_meshes() {
    let cases = [
        ("papercraft/bunny500_mm.obj", None, 14usize, 2usize),
        ("papercraft/icosphere2_r50mm.obj", None, 14, 3),
        ("papercraft/icosphere3_r50mm.obj", None, 50, 3),
        ("bunny/bunny.obj", Some(100.0), 105, 4),
    ];
    for (path, h, max_pieces, max_pages) in cases {
        let Some(m) = load(path, h) else { continue };
        let (_, rep) = check_all(&m, &a4());
        println!("{path}: {} pieces, {} pages", rep.pieces, rep.pages);
        assert!(rep.pieces <= max_pieces, "{path}: {} pieces", rep.pieces);
        assert!(rep.pages <= max_pages, "{path}: {} pages", rep.pages);
    }
}

#[test]
fn geo_checker_detects_overlap() {
    // the independent checker must be able to fail: stack two pieces
    let m = icosphere(1, 60.0);
    let opts = NetOptions { page_mm: [120.0, 120.0], margin_mm: 5.0, ..a4() };
    let (mut net, _) = unfold(&m.0, &m.1, None, &opts).unwrap();
    assert_eq!(geo_overlaps(&net), 0);
    assert!(net.pieces.len() >= 2 || !net.pieces[0].faces.is_empty());
    // duplicate the first piece's first face onto the second face position
    let f0 = net.pieces[0].faces[0].clone();
    let mut f1 = f0.clone();
    f1.corners = f0.corners.map(|c| [c[0] + 0.5, c[1] + 0.3]);
    net.pieces[0].faces.push(f1);
    assert!(geo_overlaps(&net) > 0);
    assert!(hollowface::papercraft::self_check(&net).0 > 0);
}

#[test]
fn textured_svg_affine_maps_uv_to_corners() {
    let (p, f) = cube(40.0);
    let uv: Vec<[f32; 2]> = (0..f.len() * 3)
        .map(|i| match i % 3 {
            0 => [0.1, 0.1],
            1 => [0.9, 0.2],
            _ => [0.3, 0.8],
        })
        .collect();
    let (net, _) = unfold(&p, &f, Some(&uv), &a4()).unwrap();
    let png = b"\x89PNG\r\n\x1a\nfake";
    let svg = page_svg(&net, 0, Some((png, 64, 32)), "test", false);
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let uses: Vec<_> = doc.descendants().filter(|n| n.has_tag_name("use")).collect();
    assert_eq!(uses.len(), 12);
    assert!(svg.contains("data:image/png;base64,iVBORw0KGgpmYWtl"));
    let faces: Vec<_> = net.pieces.iter().flat_map(|p| p.faces.iter()).collect();
    for (u, face) in uses.iter().zip(faces) {
        let t = u.attribute("transform").unwrap();
        let nums: Vec<f64> = t
            .trim_start_matches("matrix(")
            .trim_end_matches(')')
            .split(' ')
            .map(|s| s.parse().unwrap())
            .collect();
        let uvf = face.uv.unwrap();
        for (k, t) in uvf.iter().enumerate() {
            let px = t[0] as f64 * 64.0;
            let py = (1.0 - t[1] as f64) * 32.0;
            let x = nums[0] * px + nums[2] * py + nums[4];
            let y = nums[1] * px + nums[3] * py + nums[5];
            let c = face.corners[k];
            assert!((x - c[0]).abs() < 2e-3 && (y - c[1]).abs() < 2e-3, "affine maps uv corner");
        }
        let parent = u.parent().unwrap();
        assert!(parent.attribute("clip-path").unwrap().starts_with("url(#c"));
    }
}

#[test]
fn serde_roundtrip() {
    let m = cube(20.0);
    let (net, rep) = unfold(&m.0, &m.1, None, &a4()).unwrap();
    let s = serde_json::to_string(&net).unwrap();
    let back: hollowface::papercraft::Net = serde_json::from_str(&s).unwrap();
    assert_eq!(serde_json::to_string(&back).unwrap(), s);
    assert_eq!(back.cut_edges.len(), net.cut_edges.len());
    serde_json::to_string(&rep).unwrap();
}

#[test]
fn bad_inputs_give_errors() {
    let (p, f) = cube(10.0);
    // non-manifold: a third face on edge 0-1
    let mut p2 = p.clone();
    p2.push([5.0, -5.0, -5.0]);
    let mut f2 = f.clone();
    f2.push([0, 1, 8]);
    let e = unfold(&p2, &f2, None, &a4()).unwrap_err();
    assert!(matches!(e, UnfoldError::NonManifoldEdge { .. }), "{e}");
    assert!(e.to_string().contains("non-manifold"));
    // degenerate faces
    let mut f3 = f.clone();
    f3.push([0, 0, 1]);
    assert!(matches!(unfold(&p, &f3, None, &a4()), Err(UnfoldError::DegenerateFace { face: 12 })));
    let p4 = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
    assert!(matches!(unfold(&p4, &[[0, 1, 2]], None, &a4()), Err(UnfoldError::DegenerateFace { face: 0 })));
    // index out of range, NaN, empty, uv count
    assert!(matches!(unfold(&p, &[[0, 1, 99]], None, &a4()), Err(UnfoldError::VertexIndexOutOfRange { .. })));
    let mut p5 = p.clone();
    p5[3][1] = f64::NAN;
    assert!(matches!(unfold(&p5, &f, None, &a4()), Err(UnfoldError::NonFinitePosition { vertex: 3 })));
    assert!(matches!(unfold(&p, &[], None, &a4()), Err(UnfoldError::EmptyMesh)));
    assert!(matches!(unfold(&p, &f, Some(&[[0.0, 0.0]]), &a4()), Err(UnfoldError::UvCountMismatch { .. })));
    // too large: a 1 m cube cannot fit even one face on A4
    let (pb, fb) = cube(1000.0);
    let e = unfold(&pb, &fb, None, &a4()).unwrap_err();
    let UnfoldError::FaceTooLarge { max_scale, .. } = e.clone() else { panic!("{e}") };
    assert!(max_scale > 0.05 && max_scale < 1.0, "{max_scale}");
    assert!(e.to_string().contains("largest model scale"));
    // ... and the reported scale does fit
    let ps: Vec<[f64; 3]> = pb.iter().map(|q| q.map(|c| c * max_scale * 0.999)).collect();
    unfold(&ps, &fb, None, &a4()).expect("scaled model fits");
    // bad options
    let o = NetOptions { margin_mm: 200.0, ..a4() };
    assert!(matches!(unfold(&p, &f, None, &o), Err(UnfoldError::BadOptions(_))));
}

#[test]
fn inconsistent_orientation_is_cut_not_folded() {
    let (p, mut f) = cube(30.0);
    f[0] = [f[0][0], f[0][2], f[0][1]]; // flip one face
    let (net, rep) = unfold(&p, &f, None, &a4()).unwrap();
    assert!(rep.inconsistent_edges >= 3);
    check_geometry(&(p.clone(), f.clone()), &net);
    assert_eq!(geo_overlaps(&net), 0);
}

#[test]
fn flipped_faces_and_inside_out_meshes_are_repaired_before_unfolding() {
    use hollowface::papercraft::{PapercraftOptions, TextureMapping, make_papercraft};
    let (p, good) = cube(30.0);
    let mut one_flipped = good.clone();
    one_flipped[3] = [one_flipped[3][0], one_flipped[3][2], one_flipped[3][1]];
    let inside_out: Vec<[u32; 3]> = good.iter().map(|t| [t[0], t[2], t[1]]).collect();
    for (f, flipped) in [(&one_flipped, 1), (&inside_out, 12)] {
        let craft =
            make_papercraft(&p, f, &TextureMapping::None, &PapercraftOptions::new([210.0, 297.0], 10.0))
                .unwrap();
        assert_eq!(craft.report.reoriented_faces, flipped);
        assert_eq!(craft.report.net.inconsistent_edges, 0);
        // The printed side is the outside: every fold of a convex cube is a mountain.
        assert!(craft.net.folds.iter().all(|f| f.kind == FoldKind::Mountain));
        check_geometry(&(craft.positions.clone(), craft.triangles.clone()), &craft.net);
    }
}

#[test]
fn odd_inputs_do_not_panic() {
    // two disconnected cubes
    let (p, f) = cube(20.0);
    let mut p2 = p.clone();
    p2.extend(p.iter().map(|q| [q[0] + 50.0, q[1], q[2]]));
    let mut f2 = f.clone();
    f2.extend(f.iter().map(|t| t.map(|i| i + 8)));
    let (net, rep) = check_all(&(p2, f2), &a4());
    assert_eq!(rep.pieces, 2);
    assert_eq!(net.cut_edges.len(), 2 * 7);
    // a face doubled with flipped orientation (a zero-volume sliver pair)
    let p3 = vec![[0.0, 0.0, 0.0], [30.0, 0.0, 0.0], [0.0, 30.0, 0.0]];
    let (net, _) = unfold(&p3, &[[0, 1, 2], [0, 2, 1]], None, &a4()).unwrap();
    assert_eq!(geo_overlaps(&net), 0);
    check_geometry(&(p3.clone(), vec![[0, 1, 2], [0, 2, 1]]), &net);
    // the same face twice, same orientation: edges inconsistent -> cut
    let (net, rep) = unfold(&p3, &[[0, 1, 2], [0, 1, 2]], None, &a4()).unwrap();
    assert_eq!(rep.pieces, 2);
    assert_eq!(rep.inconsistent_edges, 3);
    assert_eq!(geo_overlaps(&net), 0);
    // a single long sliver-ish but valid face
    let p4 = vec![[0.0, 0.0, 0.0], [150.0, 0.0, 0.0], [75.0, 0.5, 0.0]];
    let (net, _) = unfold(&p4, &[[0, 1, 2]], None, &a4()).unwrap();
    assert_eq!(net.pieces.len(), 1);
}

/// Every cut edge is glued by hand: a mark (no tab) is a defect, at most 2 % of the cut edges (measured: 0,
/// 0, 1 of 694, 0).
#[test]
fn reference_meshes_few_marks() {
    let cases = [
        ("papercraft/bunny500_mm.obj", None, 0.02),
        ("papercraft/icosphere2_r50mm.obj", None, 0.02),
        ("papercraft/icosphere3_r50mm.obj", None, 0.02),
        ("bunny/bunny.obj", Some(100.0), 0.02),
    ];
    for (path, h, max_frac) in cases {
        let Some(m) = load(path, h) else { continue };
        let (net, rep) = unfold(&m.0, &m.1, None, &a4()).unwrap();
        assert_eq!(rep.overlaps, 0, "{path}");
        assert_eq!(geo_overlaps(&net), 0, "{path}");
        let frac = rep.marks as f64 / rep.cut_edges.max(1) as f64;
        println!("{path}: {} marks / {} cut edges", rep.marks, rep.cut_edges);
        assert!(frac <= max_frac, "{path}: mark fraction {frac:.3}");
    }
}

/// A fine sphere's vertices have defects of about 1°: every slit its pieces leave is too narrow for a tab.
/// They are opened whether the growth was guarded against them or not, so almost every cut edge has a tab.
#[test]
fn narrow_slits_are_opened() {
    let off = NetOptions { slit_leaf_deg: Some(0.0), ..a4() };
    let m = icosphere(3, 50.0);
    for opts in [off, a4()] {
        let (_, rep) = check_all(&m, &opts);
        println!("{rep:?}");
        assert!(rep.marks as f64 <= 0.02 * rep.cut_edges as f64, "{rep:?}");
    }
}
