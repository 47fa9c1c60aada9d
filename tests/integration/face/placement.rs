//! The face prior on face meshes that are not instances of the face space, vertex for vertex: eos' own
//! `sfm_reference.obj` (845 vertices), a front crop of the mean face and the mean with its vertices
//! shuffled, each with a smile and a sad pose made the way the smile example makes them (the expression's
//! offsets added to the rest mesh's vertices). The prior must place the face space itself (no landmarks)
//! and act as it does on the instance: the distance to the fitted face at least 40 % shorter, the face's
//! footprint over 80 % of the surface. A surface that is no face is an error or a warning, never a silent
//! prior. Skips when `../shared/data/sfm` is absent (the model is non-commercial and never copied here).

use super::common::{sfm_dir, surrey_space};
use hollowface::face::place::is_instance;
use hollowface::face::{Alignment, Expression, FacePrior, FaceSpace, PriorReport};
use hollowface::heightfield::{RasterOptions, rasterize};
use hollowface::math::Vec3;
use hollowface::mesh::{Animation, Mesh, MeshParts, Pose};
use hollowface::relief::{ReliefOptions, make_relief};
use hollowface::solver::PoissonSolver;
use hollowface::weights::{WeightsOptions, solve_weights};

/// The offsets of an expression, per face-space vertex.
fn offsets(fs: &FaceSpace, name: &str) -> Vec<Vec3> {
    let Some(Expression::Blendshapes(b)) = &fs.expression else { panic!("blendshapes") };
    let b = b.iter().find(|s| s.name == name).expect("expression");
    b.deformation.chunks_exact(3).map(|d| Vec3::new(d[0], d[1], d[2])).collect()
}

/// A face mesh whose vertex `k` is face-space vertex `source[k]`, at `positions[k]`, with the smile and
/// the sad pose (the expressions' offsets of those vertices added).
fn animation(fs: &FaceSpace, positions: Vec<Vec3>, source: &[usize], triangles: Vec<[u32; 3]>) -> Animation {
    let poses = ["happiness", "sadness"]
        .iter()
        .map(|name| {
            let d = offsets(fs, name);
            Pose {
                name: name.to_string(),
                positions: positions.iter().zip(source).map(|(p, &k)| p + d[k]).collect(),
            }
        })
        .collect();
    let rest = Mesh::new(MeshParts { positions, triangles, ..MeshParts::default() }).unwrap();
    Animation::new(rest, poses).unwrap()
}

fn mean(fs: &FaceSpace) -> Vec<Vec3> {
    fs.mean_vertices().into_iter().map(|p| Vec3::new(p[0], p[1], p[2])).collect()
}

/// The mean face with its vertices in a scrambled order (a fixed permutation).
fn shuffled(fs: &FaceSpace) -> Animation {
    let n = fs.vertex_count();
    let mut order: Vec<usize> = (0..n).collect();
    let mut state = 0x2545_f491_4f6c_dd1du64;
    for i in (1..n).rev() {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        order.swap(i, (state % (i as u64 + 1)) as usize);
    }
    let mut new_of = vec![0u32; n];
    for (k, &v) in order.iter().enumerate() {
        new_of[v] = k as u32;
    }
    let m = mean(fs);
    let positions = order.iter().map(|&v| m[v]).collect();
    let triangles = fs.triangles.iter().map(|t| t.map(|v| new_of[v as usize])).collect();
    animation(fs, positions, &order, triangles)
}

/// The front of the mean face: the triangles whose corners are all in front of the ears and inside a box
/// around the eyes, nose and mouth, and only the vertices they use.
fn front_crop(fs: &FaceSpace) -> Animation {
    let m = mean(fs);
    let inside = |p: &Vec3| p.z > -45.0 && p.x.abs() < 62.0 && p.y > -95.0 && p.y < 60.0;
    let kept: Vec<[u32; 3]> =
        fs.triangles.iter().filter(|t| t.iter().all(|&v| inside(&m[v as usize]))).copied().collect();
    let mut new_of = vec![u32::MAX; m.len()];
    let mut source = Vec::new();
    for t in &kept {
        for &v in t {
            if new_of[v as usize] == u32::MAX {
                new_of[v as usize] = source.len() as u32;
                source.push(v as usize);
            }
        }
    }
    let positions = source.iter().map(|&v| m[v]).collect();
    let triangles = kept.iter().map(|t| t.map(|v| new_of[v as usize])).collect();
    animation(fs, positions, &source, triangles)
}

/// eos' reference mesh: its 845 vertices are the face space's first 845, in the same order.
fn reference(fs: &FaceSpace) -> Option<Animation> {
    let dir = sfm_dir()?;
    let (mesh, _) = hollowface::io::obj::load_obj(&dir.join("sfm_reference.obj")).unwrap();
    assert_eq!(mesh.vertex_count(), 845);
    let source: Vec<usize> = (0..845).collect();
    Some(animation(fs, mesh.positions().to_vec(), &source, mesh.triangles().to_vec()))
}

/// The relief of an animation with the prior, placed as the command line places it (the mesh is not an
/// instance, so without landmarks), at 256².
fn prior_on(fs: &FaceSpace, animation: &Animation) -> hollowface::Result<PriorReport> {
    let rest = animation.rest();
    let positions: Vec<[f64; 3]> = rest.positions().iter().map(|p| [p.x, p.y, p.z]).collect();
    assert!(!is_instance(fs, &positions, rest.triangles()), "the test mesh is not an instance");
    let weights = solve_weights(animation, &WeightsOptions::default()).unwrap();
    let (field, _, _) =
        rasterize(rest, &weights.values, &RasterOptions::default().with_resolution(256)).unwrap();
    let mut options = ReliefOptions::default();
    options.prior = Some(FacePrior::new(fs.clone(), 0.2, Alignment::Icp));
    let (_, report) = make_relief(&field, &options, &mut PoissonSolver::new())?;
    Ok(report.prior.expect("the prior ran"))
}

/// `reduction`: the distance to the fitted face must fall by at least this fraction (issue 20's target 0.4).
fn assert_acts(what: &str, prior: &PriorReport, reduction: f64) {
    let d = &prior.deform;
    println!(
        "{what}: {} (mismatch {:.3}), scale {:.4}, fit rms {:.3} -> {:.3} ({:.2} % of the face), footprint {} cells, \
         {:.3} of the surface, {:.3} of the face; distance {:.3} -> {:.3}; Laplacian change {:.3}; coefficients {:.2?}",
        prior.alignment,
        prior.alignment_rms,
        prior.scale,
        prior.fit_rms[0],
        prior.fit_rms[1],
        100.0 * prior.relative_fit_rms,
        d.footprint_cells,
        prior.footprint_of_surface,
        prior.footprint_of_face,
        d.distance_before,
        d.distance_after,
        d.relative_laplacian_change,
        &prior.coefficients[..3]
    );
    assert_eq!(prior.alignment, "search", "{what}");
    assert!((prior.scale - 1.0).abs() < 0.1, "{what}: the face is at its own size: scale {}", prior.scale);
    assert!(prior.footprint_of_surface > 0.8, "{what}: footprint {}", prior.footprint_of_surface);
    assert!(d.distance_after <= (1.0 - reduction) * d.distance_before, "{what}: {d:?}");
    assert!(prior.warnings.is_empty(), "{what}: {:?}", prior.warnings);
}

#[test]
fn the_prior_places_eos_reference_mesh() {
    let Some(fs) = surrey_space() else { return };
    let Some(animation) = reference(&fs) else { return };
    // Issue 20's 40 %: measured 1.738 -> 1.031 (40.7 %) with ν from the footprint's own scale.
    assert_acts("sfm_reference.obj", &prior_on(&fs, &animation).unwrap(), 0.4);
}

#[test]
fn the_prior_places_a_front_crop_of_the_mean() {
    let Some(fs) = surrey_space() else { return };
    let animation = front_crop(&fs);
    assert!(animation.rest().vertex_count() < fs.vertex_count() * 9 / 10);
    assert_acts("front crop", &prior_on(&fs, &animation).unwrap(), 0.4);
}

#[test]
fn the_prior_places_the_mean_with_shuffled_vertices() {
    let Some(fs) = surrey_space() else { return };
    // Measured: 1.609 → 0.873 (45.7 %) at 256².
    assert_acts("shuffled mean", &prior_on(&fs, &shuffled(&fs)).unwrap(), 0.4);
}

#[test]
fn a_misplaced_face_is_reported_as_implausible() {
    let Some(fs) = surrey_space() else { return };
    let Some(dir) = sfm_dir() else { return };
    // eos' reference mesh with its lower third sheared down and forward (a jaw drop): λ = 0 runs across the
    // face, Ŝ is flat along it, and the search lands at 1.67 times the face's size (0.97 with the smile's
    // poses). The fit then needs a shape no face has, and says so.
    let (mesh, _) = hollowface::io::obj::load_obj(&dir.join("sfm_reference.obj")).unwrap();
    let (lo, hi) = mesh
        .positions()
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.y), hi.max(p.y)));
    let cut = lo + 0.35 * (hi - lo);
    let jaw = mesh
        .positions()
        .iter()
        .map(|p| {
            let t = ((cut - p.y) / (cut - lo)).max(0.0);
            Vec3::new(p.x, p.y - 8.0 * t, p.z + 4.0 * t)
        })
        .collect();
    let animation = Animation::new(mesh, vec![Pose { name: "jaw".into(), positions: jaw }]).unwrap();
    let prior = prior_on(&fs, &animation).unwrap();
    let largest = prior.pulled_coefficients.iter().fold(0.0f64, |m, c| m.max(c.abs()));
    println!(
        "jaw: scale {:.3}, largest coefficient {largest:.1}σ, warnings {:?}",
        prior.scale, prior.warnings
    );
    assert!(largest > 5.0, "the case misplaces the face: {prior:?}");
    assert!(
        prior.warnings.iter().any(|w| w.to_string().contains("not a plausible face")),
        "{:?}",
        prior.warnings
    );
}

#[test]
fn only_a_real_instance_takes_the_correspondence_path() {
    let Some(fs) = surrey_space() else { return };
    let m = fs.mean_vertices();
    assert!(is_instance(&fs, &m, &fs.triangles));
    // A +2σ face turned, moved and scaled is still one, with its triangles in another order.
    let face = fs.instance(&[2.0, 2.0, 2.0], &[]).unwrap();
    let moved: Vec<[f64; 3]> =
        face.iter().map(|p| [0.01 * p[1] + 0.5 * p[0] + 3.0, 0.5 * p[1] - 0.01 * p[0], 0.5 * p[2]]).collect();
    let mut triangles = fs.triangles.clone();
    triangles.reverse();
    assert!(is_instance(&fs, &moved, &triangles));
    // One unused vertex more, the vertices shuffled, or the vertices scrambled with the model's triangles:
    // not an instance.
    let mut extra = m.clone();
    extra.push([0.0; 3]);
    assert!(!is_instance(&fs, &extra, &fs.triangles));
    let s = shuffled(&fs);
    let p: Vec<[f64; 3]> = s.rest().positions().iter().map(|v| [v.x, v.y, v.z]).collect();
    assert!(!is_instance(&fs, &p, s.rest().triangles()));
    assert!(!is_instance(&fs, &p, &fs.triangles));
}

#[test]
fn a_surface_that_is_no_face_fails_loudly() {
    let Some(fs) = surrey_space() else { return };
    // A low dome (a spherical cap) of the face's size: no pose of a face fits it.
    let (n, r) = (40usize, 90.0f64);
    let mut positions = Vec::new();
    for i in 0..=n {
        for j in 0..=n {
            let (x, y) = (-r + 2.0 * r * i as f64 / n as f64, -r + 2.0 * r * j as f64 / n as f64);
            let z = (r * r - 0.5 * (x * x + y * y)).max(0.0).sqrt() * 0.3;
            positions.push(Vec3::new(x, y, z));
        }
    }
    let k = |i: usize, j: usize| (i * (n + 1) + j) as u32;
    let mut triangles = Vec::new();
    for i in 0..n {
        for j in 0..n {
            triangles.push([k(i, j), k(i + 1, j), k(i + 1, j + 1)]);
            triangles.push([k(i, j), k(i + 1, j + 1), k(i, j + 1)]);
        }
    }
    let rest =
        Mesh::new(MeshParts { positions: positions.clone(), triangles, ..MeshParts::default() }).unwrap();
    let bent: Vec<Vec3> = positions.iter().map(|p| p + Vec3::new(0.0, 0.0, 0.02 * p.x.max(0.0))).collect();
    let animation = Animation::new(rest, vec![Pose { name: "bend".into(), positions: bent }]).unwrap();
    match prior_on(&fs, &animation) {
        Err(e) => {
            println!("error: {e}");
            assert!(e.to_string().contains("face prior"), "{e}");
        }
        Ok(prior) => {
            println!("warnings: {:?}", prior.warnings);
            assert!(!prior.warnings.is_empty(), "a dome fitted as a face without a warning: {prior:?}");
        }
    }
}

/// Writes an animation's rest mesh and poses as OBJ files (in a temporary folder: derived from the model,
/// never kept).
fn write_objs(dir: &std::path::Path, animation: &Animation) {
    let header = "test mesh";
    let rest = animation.rest();
    std::fs::write(dir.join("rest.obj"), hollowface::io::obj::encode_obj(rest, header, None)).unwrap();
    for pose in animation.poses() {
        let mesh = Mesh::new(MeshParts {
            positions: pose.positions.clone(),
            triangles: rest.triangles().to_vec(),
            ..MeshParts::default()
        })
        .unwrap();
        let name = format!("{}.obj", pose.name);
        std::fs::write(dir.join(name), hollowface::io::obj::encode_obj(&mesh, header, None)).unwrap();
    }
}

#[test]
fn the_command_line_places_a_shuffled_mesh_and_says_how() {
    let Some(fs) = surrey_space() else { return };
    let Some(dir) = sfm_dir() else { return };
    let tmp = crate::util::TempDir::new("face-placement-cli");
    write_objs(tmp.path(), &shuffled(&fs));
    let (shape, blend) = (dir.join("sfm_shape_3448.bin"), dir.join("expression_blendshapes_3448.bin"));
    let args = [
        "relief",
        "--mesh",
        "rest.obj",
        "--pose",
        "happiness.obj",
        "--pose",
        "sadness.obj",
        "--face-space",
        shape.to_str().unwrap(),
        "--blendshapes",
        blend.to_str().unwrap(),
        "--resolution",
        "192",
        "-o",
        "out",
        "-q",
    ];
    let out = crate::util::hollowface(tmp.path(), &args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.join("out/report.json")).unwrap()).unwrap();
    let prior = &report["relief"]["prior"];
    assert_eq!(prior["alignment"], "search", "{prior}");
    let d = &prior["deform"];
    let (before, after) = (d["distance_before"].as_f64().unwrap(), d["distance_after"].as_f64().unwrap());
    // At 192² (measured 0.77 → 0.54): the same pull as the library test above, through the command line.
    assert!(after <= 0.75 * before, "{d}");
    assert!(prior["footprint_of_surface"].as_f64().unwrap() > 0.8, "{prior}");
    assert!((prior["scale"].as_f64().unwrap() - 1.0).abs() < 0.1, "{prior}");
}

#[test]
fn a_failed_placement_is_an_error_on_the_command_line() {
    let Some(dir) = sfm_dir() else { return };
    let tmp = crate::util::TempDir::new("face-placement-fails");
    // A box seen from the front, turning: a flat front with a step, nothing like a face.
    let mut s = String::from("# a box\n");
    let (w, h, d) = (150.0, 190.0, 20.0);
    for (x, y, z) in [
        (0.0, 0.0, 0.0),
        (w, 0.0, 0.0),
        (w, h, 0.0),
        (0.0, h, 0.0),
        (0.0, 0.0, d),
        (w, 0.0, d),
        (w, h, d),
        (0.0, h, d),
    ] {
        s += &format!("v {x} {y} {z}\n");
    }
    s += "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";
    std::fs::write(tmp.join("box.obj"), &s).unwrap();
    let turned: String = s
        .lines()
        .map(|l| match l.strip_prefix("v ") {
            Some(v) => {
                let p: Vec<f64> = v.split(' ').map(|x| x.parse().unwrap()).collect();
                format!("v {} {} {}\n", p[0], p[1], p[2] + 0.1 * p[0])
            }
            None => format!("{l}\n"),
        })
        .collect();
    std::fs::write(tmp.join("turned.obj"), turned).unwrap();
    let shape = dir.join("sfm_shape_3448.bin");
    let args = [
        "relief",
        "--mesh",
        "box.obj",
        "--pose",
        "turned.obj",
        "--face-space",
        shape.to_str().unwrap(),
        "-o",
        "out",
    ];
    let out = crate::util::hollowface(tmp.path(), &args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("{stderr}");
    if out.status.success() {
        assert!(
            stderr.contains("warning") && stderr.contains("face prior"),
            "a box fitted silently: {stderr}"
        );
    } else {
        assert_eq!(out.status.code(), Some(1), "{stderr}");
        assert!(stderr.contains("face prior") && stderr.contains("--face-landmarks"), "{stderr}");
        assert!(!tmp.join("out").exists());
    }
}

#[test]
fn a_repeated_expression_is_an_error() {
    let Some(dir) = sfm_dir() else { return };
    let tmp = crate::util::TempDir::new("face-repeated-expression");
    let (shape, blend) = (dir.join("sfm_shape_3448.bin"), dir.join("expression_blendshapes_3448.bin"));
    let base = ["face-space", shape.to_str().unwrap(), "--blendshapes", blend.to_str().unwrap()];
    for extra in [
        &["--expression", "happiness=1", "--expression", "happiness=0.5"][..],
        &["--expression", "happiness=1", "--expression", "3=1"][..],
        &["--coefficient", "0=1", "--coefficient", "0=2"][..],
    ] {
        let args: Vec<&str> = base.iter().chain(extra).chain(&["--obj", "face.obj"]).copied().collect();
        let out = crate::util::hollowface(tmp.path(), &args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{extra:?}: {stderr}");
        assert!(stderr.contains("twice"), "{stderr}");
        assert!(!tmp.join("face.obj").exists());
    }
    // Two different expressions are fine.
    let args: Vec<&str> = base
        .iter()
        .chain(&["--expression", "happiness=1", "--expression", "sadness=0.5", "--obj", "face.obj"])
        .copied()
        .collect();
    assert!(crate::util::hollowface(tmp.path(), &args).status.success());
}
