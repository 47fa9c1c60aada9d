//! The face prior on the Surrey smile example (the model's mean as the rest mesh, mean + happiness and mean +
//! sadness as the poses): closer to the face space, the smile's λ kept, α = 0 exactly the plain relief.
//! Skips when `../shared/data/sfm` is absent (the model is non-commercial and never copied here).

use super::common::sfm_dir;
use hollowface::face::{Alignment, Expression, FacePrior, FaceSpace};
use hollowface::heightfield::{HeightField, RasterOptions, RasterReport, rasterize};
use hollowface::io::face_space::load_face_space;
use hollowface::mesh::{Animation, Mesh, MeshParts, Pose};
use hollowface::relief::{Relief, ReliefOptions, make_relief};
use hollowface::solver::PoissonSolver;
use hollowface::weights::{WeightsOptions, solve_weights};

fn expression(fs: &FaceSpace, name: &str) -> Vec<f64> {
    let Some(Expression::Blendshapes(b)) = &fs.expression else { panic!("blendshapes") };
    b.iter().map(|s| if s.name == name { 1.0 } else { 0.0 }).collect()
}

struct Example {
    fs: FaceSpace,
    field: HeightField,
    raster: RasterReport,
    rest: Mesh,
}

/// The smile example at a resolution, or `None` when the data is absent.
fn example(resolution: usize) -> Option<Example> {
    let dir = sfm_dir()?;
    let fs =
        load_face_space(&dir.join("sfm_shape_3448.bin"), Some(&dir.join("expression_blendshapes_3448.bin")))
            .unwrap();
    let to_vec3 = |v: Vec<[f64; 3]>| {
        v.into_iter().map(|p| hollowface::math::Vec3::new(p[0], p[1], p[2])).collect::<Vec<_>>()
    };
    let mean = to_vec3(fs.instance(&[], &[]).unwrap());
    let rest =
        Mesh::new(MeshParts { positions: mean, triangles: fs.triangles.clone(), ..MeshParts::default() })
            .unwrap();
    let poses = ["happiness", "sadness"]
        .iter()
        .map(|n| Pose {
            name: n.to_string(),
            positions: to_vec3(fs.instance(&[], &expression(&fs, n)).unwrap()),
        })
        .collect();
    let animation = Animation::new(rest.clone(), poses).unwrap();
    let weights = solve_weights(&animation, &WeightsOptions::default()).unwrap();
    let (field, raster, _) =
        rasterize(&rest, &weights.values, &RasterOptions::default().with_resolution(resolution)).unwrap();
    Some(Example { fs, field, raster, rest })
}

fn relief(ex: &Example, alpha: Option<f64>) -> (Relief, hollowface::relief::ReliefReport) {
    let mut options = ReliefOptions::default();
    if let Some(a) = alpha {
        let placed = ex.rest.positions().iter().map(|p| [p.x, p.y, p.z - ex.raster.base_z]).collect();
        options.prior = Some(FacePrior::new(ex.fs.clone(), a, Alignment::Correspondence(placed)));
    }
    make_relief(&ex.field, &options, &mut PoissonSolver::new()).unwrap()
}

#[test]
fn alpha_zero_is_exactly_the_relief_without_the_prior() {
    let Some(ex) = example(128) else { return };
    let (plain, _) = relief(&ex, None);
    let (zero, report) = relief(&ex, Some(0.0));
    assert_eq!(plain.field.height, zero.field.height);
    assert!(report.prior.is_none());
}

#[test]
fn the_prior_pulls_towards_the_face_and_keeps_the_smile() {
    let Some(ex) = example(256) else { return };
    let (plain, _) = relief(&ex, None);
    let (pulled, report) = relief(&ex, Some(0.2));
    let prior = report.prior.expect("the prior ran");
    println!("{prior:?}");
    assert_eq!(prior.alignment, "correspondence");
    assert!(prior.alignment_rms < 1e-6, "the source is the face space's mean: {}", prior.alignment_rms);
    // Closer to the face space: the distance to the fitted face drops visibly, the detail changes boundedly.
    let d = &prior.deform;
    assert!(d.distance_after < 0.8 * d.distance_before, "{d:?}");
    assert!(d.distance_after > 0.1 * d.distance_before, "not dominating: {d:?}");
    assert!(d.relative_laplacian_change < 1.0, "{d:?}");
    // The fit explains the surface: its residual falls far below the start's.
    assert!(prior.fit_rms[1] < 0.1 * prior.fit_rms[0], "{:?}", prior.fit_rms);
    // The smile's λ: the relief with the prior carries the same λ, and where the mouth is hollow
    // (λ < −0.5) its slopes keep the sign pattern of the relief without the prior (eq. 11 keeps the signs).
    assert_eq!(pulled.lambda, plain.lambda);
    let g = ex.field.grid;
    let (mut agree, mut total, mut dot, mut np, mut nq) = (0, 0, 0.0, 0.0, 0.0);
    for i in 0..g.height {
        for j in 0..g.width - 1 {
            let (a, b) = (g.index(i, j), g.index(i, j + 1));
            if !(ex.field.mask[a] && ex.field.mask[b]) || 0.5 * (plain.lambda[a] + plain.lambda[b]) > -0.5 {
                continue;
            }
            let p = (plain.field.height[b] - plain.field.height[a]) / g.cell_size;
            let q = (pulled.field.height[b] - pulled.field.height[a]) / g.cell_size;
            if p.abs() < 0.05 {
                continue;
            }
            total += 1;
            agree += usize::from(p.signum() == q.signum());
            dot += p * q;
            np += p * p;
            nq += q * q;
        }
    }
    assert!(total > 50, "the smile moves the mouth: {total} hollow edges");
    let (kept, correlation) = (agree as f64 / total as f64, dot / (np * nq).sqrt());
    println!("hollow mouth edges {total}: sign kept {kept:.3}, slope correlation {correlation:.3}");
    assert!(kept > 0.8 && correlation > 0.8, "{kept} {correlation}");
}

#[test]
fn landmarks_place_the_face_space_like_the_correspondence() {
    let Some(ex) = example(128) else { return };
    let Some(dir) = sfm_dir() else { return };
    let map = hollowface::face::align::parse_landmark_map(
        &std::fs::read_to_string(dir.join("ibug_to_sfm.txt")).unwrap(),
    )
    .unwrap();
    let placed: Vec<[f64; 3]> =
        ex.rest.positions().iter().map(|p| [p.x, p.y, p.z - ex.raster.base_z]).collect();
    let points: Vec<(u32, [f64; 3])> =
        (1..=68).filter_map(|ib| map.vertex(ib).map(|v| (ib, placed[v as usize]))).collect();
    assert!(points.len() >= 40, "{} mapped landmarks", points.len());
    let mut options = ReliefOptions::default();
    options.prior = Some(FacePrior::new(ex.fs.clone(), 0.2, Alignment::Landmarks { map, points }));
    let (_, report) = make_relief(&ex.field, &options, &mut PoissonSolver::new()).unwrap();
    let prior = report.prior.unwrap();
    assert_eq!(prior.alignment, "landmarks");
    assert!(prior.alignment_rms < 1e-6, "{}", prior.alignment_rms);
    assert!((prior.scale - 1.0).abs() < 0.1, "{}", prior.scale);
    assert!(prior.deform.distance_after < prior.deform.distance_before);
}
