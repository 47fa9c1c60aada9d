//! The pull of the face prior (eq. 7) and eq. 11 around it: α acts the same at any resolution, the relief
//! with the prior is as smooth across λ = 0 as the one without, and the prior acts on a portrait (the Mona
//! Lisa), whose face covers a small part of the picture. Skips when `../shared/data/sfm` (non-commercial,
//! never copied here) or `../shared/data/portrait` is absent.

use super::common::{sfm_dir, surrey_space};
use hollowface::face::align::{parse_landmark_map, parse_model_contours};
use hollowface::face::fit2d::LandmarkFitOptions;
use hollowface::face::{Alignment, Expression, FacePrior, FaceSpace};
use hollowface::heightfield::{HeightField, RasterOptions, rasterize};
use hollowface::io::image::decode_picture;
use hollowface::io::landmarks::decode_landmarks;
use hollowface::math::Vec3;
use hollowface::mesh::{Animation, Mesh, MeshParts, Pose, Texture};
use hollowface::portrait::{PortraitPoses, fit_portrait, portrait_scene};
use hollowface::relief::{Relief, ReliefOptions, ReliefReport, make_relief};
use hollowface::solver::PoissonSolver;
use hollowface::weights::{WeightsOptions, solve_weights};

fn vec3(v: Vec<[f64; 3]>) -> Vec<Vec3> {
    v.into_iter().map(|p| Vec3::new(p[0], p[1], p[2])).collect()
}

/// The face space's mean as the rest mesh and mean + each named blendshape as a pose, rasterised at a
/// resolution: the height field and the rest mesh's vertices in the relief's frame (the correspondence).
fn expression_example(fs: &FaceSpace, poses: &[&str], resolution: usize) -> (HeightField, Vec<[f64; 3]>) {
    let Some(Expression::Blendshapes(shapes)) = &fs.expression else { panic!("blendshapes") };
    let rest = Mesh::new(MeshParts {
        positions: vec3(fs.instance(&[], &[]).unwrap()),
        triangles: fs.triangles.clone(),
        ..MeshParts::default()
    })
    .unwrap();
    let poses = poses
        .iter()
        .map(|name| {
            let weights: Vec<f64> = shapes.iter().map(|s| f64::from(u8::from(s.name == *name))).collect();
            Pose { name: name.to_string(), positions: vec3(fs.instance(&[], &weights).unwrap()) }
        })
        .collect();
    let animation = Animation::new(rest.clone(), poses).unwrap();
    let weights = solve_weights(&animation, &WeightsOptions::default()).unwrap();
    let (field, raster, _) =
        rasterize(&rest, &weights.values, &RasterOptions::default().with_resolution(resolution)).unwrap();
    let placed = rest.positions().iter().map(|p| [p.x, p.y, p.z - raster.base_z]).collect();
    (field, placed)
}

/// The relief without the prior and with it at α.
fn reliefs(
    fs: &FaceSpace,
    field: &HeightField,
    placed: Vec<[f64; 3]>,
    alpha: f64,
) -> (Relief, Relief, ReliefReport) {
    let (plain, _) = make_relief(field, &ReliefOptions::default(), &mut PoissonSolver::new()).unwrap();
    let mut options = ReliefOptions::default();
    options.prior = Some(FacePrior::new(fs.clone(), alpha, Alignment::Correspondence(placed)));
    let (pulled, report) = make_relief(field, &options, &mut PoissonSolver::new()).unwrap();
    (plain, pulled, report)
}

/// The largest second difference of the relief's heights (per cell, in units of the cell: a change of
/// slope) over the cells where |λ| < `band`, along rows and columns, on three masked cells.
fn largest_second_difference(relief: &Relief, band: f64) -> f64 {
    let f = &relief.field;
    let g = f.grid;
    let mut largest: f64 = 0.0;
    for i in 1..g.height - 1 {
        for j in 1..g.width - 1 {
            let k = g.index(i, j);
            if !f.mask[k] || relief.lambda[k].abs() >= band {
                continue;
            }
            for (a, b) in [(k - 1, k + 1), (k - g.width, k + g.width)] {
                if f.mask[a] && f.mask[b] {
                    let second = (f.height[a] - 2.0 * f.height[k] + f.height[b]) / g.cell_size;
                    largest = largest.max(second.abs());
                }
            }
        }
    }
    largest
}

#[test]
fn alpha_acts_the_same_at_every_resolution() {
    let Some(fs) = surrey_space() else { return };
    let mut figures = Vec::new();
    for resolution in [256, 2048] {
        let (field, placed) = expression_example(&fs, &["happiness", "sadness"], resolution);
        let (_, _, report) = reliefs(&fs, &field, placed, 0.2);
        let d = report.prior.expect("the prior ran").deform;
        let pull = 1.0 - d.distance_after / d.distance_before;
        println!(
            "{resolution}²: distance {:.3} → {:.3} ({:.1} %), relative Laplacian change {:.3}, solved on {}",
            d.distance_before,
            d.distance_after,
            100.0 * pull,
            d.relative_laplacian_change,
            d.solve_resolution
        );
        figures.push((pull, d.relative_laplacian_change, d.solve_resolution));
    }
    let (low, high) = (figures[0], figures[1]);
    // The same face on 8 × 8 times the cells: solved on blocks of the same size relative to the face (its
    // footprint covers 103² of them; measured 139 and 135 along the window's longer side, with the margin).
    assert!([low.2, high.2].iter().all(|r| (120..=160).contains(r)), "{figures:?}");
    assert!(low.2.abs_diff(high.2) <= 8, "{figures:?}");
    // The same relative Laplacian change (within 20 %: measured 0.400 and 0.373).
    assert!((high.1 / low.1 - 1.0).abs() <= 0.2, "relative Laplacian change {} vs {}", low.1, high.1);
    // The pull, over the whole footprint: 32.8 % and 29.1 %. Most of what is left lies within two blocks of
    // the seams, where the face ends inside the surface and the pull fades out: there the difference to the
    // face is finer than a block (Ŝ's rim at the face's outline, steeper on finer cells), and eq. 7 keeps
    // what is finer than a block.
    assert!((high.0 / low.0 - 1.0).abs() <= 0.25, "pull {} vs {}", low.0, high.0);
    assert!(
        low.0 > 0.25 && high.0 > 0.25 && low.1 < 1.0 && high.1 < 1.0,
        "visible, not dominating: {figures:?}"
    );
}

#[test]
fn the_prior_adds_no_crease_along_lambda_zero() {
    let Some(fs) = surrey_space() else { return };
    // Eq. 11's sign is blended over |λ| < 0.5: the crease measure covers the λ = 0 curve itself, and that
    // band up to its edge.
    for poses in [&["happiness", "sadness"][..], &["surprise"], &["fear"]] {
        let (field, placed) = expression_example(&fs, poses, 384);
        let (plain, pulled, report) = reliefs(&fs, &field, placed, 0.2);
        let d = report.prior.expect("the prior ran").deform;
        assert!(plain.lambda.iter().any(|&l| l < -0.1), "{poses:?}: the expression makes hollow parts");
        assert!(d.distance_after < 0.8 * d.distance_before, "{poses:?}: the prior acts: {d:?}");
        for band in [0.1, 0.3, 0.5] {
            let without = largest_second_difference(&plain, band);
            let with = largest_second_difference(&pulled, band);
            println!(
                "{poses:?}: largest second difference over |λ| < {band} {without:.4} without the prior, {with:.4} \
                 with it ({:.2}×); distance {:.3} → {:.3}",
                with / without,
                d.distance_before,
                d.distance_after
            );
            assert!(
                with <= 1.5 * without,
                "{poses:?}, |λ| < {band}: {with} against {without} without the prior"
            );
        }
    }
}

#[test]
fn the_prior_acts_on_a_portrait() {
    let Some(fs) = surrey_space() else { return };
    let Some(dir) = sfm_dir() else { return };
    let portrait = dir.join("../portrait");
    if !portrait.join("monalisa.jpg").is_file() {
        println!("SKIP: {} has no monalisa.jpg", portrait.display());
        return;
    }
    let picture = decode_picture(&std::fs::read(portrait.join("monalisa.jpg")).unwrap()).unwrap();
    let points =
        decode_landmarks(&std::fs::read_to_string(portrait.join("monalisa.pts")).unwrap(), "pts").unwrap();
    let map = parse_landmark_map(&std::fs::read_to_string(dir.join("ibug_to_sfm.txt")).unwrap()).unwrap();
    let contours =
        parse_model_contours(&std::fs::read_to_string(dir.join("sfm_model_contours.json")).unwrap()).unwrap();
    let poses = PortraitPoses {
        expressions: vec![("happiness".into(), 1.0), ("sadness".into(), 1.0)],
        eye_angle_deg: None,
    };
    let options = LandmarkFitOptions::default();
    let contours = Some((contours.0.as_slice(), contours.1.as_slice()));
    let pf = fit_portrait(&fs, &map, contours, &points, picture.height, &poses, &options).unwrap();
    let texture = Texture::new(picture.width, picture.height, picture.pixels.clone()).unwrap();
    let scene = portrait_scene(&texture, &pf.face, &fs.triangles, pf.poses.clone()).unwrap();
    let weights = solve_weights(&scene.animation, &WeightsOptions::default()).unwrap();
    let (field, raster, _) =
        rasterize(scene.animation.rest(), &weights.values, &RasterOptions::default().with_resolution(512))
            .unwrap();
    let placed = pf.face.iter().map(|p| [p.x, p.y, p.z - raster.base_z]).collect();
    let (plain, pulled, report) = reliefs(&fs, &field, placed, 0.2);
    let d = report.prior.expect("the prior ran").deform;
    let pull = 1.0 - d.distance_after / d.distance_before;
    let (without, with) = (largest_second_difference(&plain, 0.5), largest_second_difference(&pulled, 0.5));
    println!(
        "Mona Lisa at 512: distance {:.3} → {:.3} ({:.1} %) over {} cells, relative Laplacian change {:.3}, \
         solved on {}; largest second difference over |λ| < 0.5 {without:.4} → {with:.4}",
        d.distance_before,
        d.distance_after,
        100.0 * pull,
        d.footprint_cells,
        d.relative_laplacian_change,
        d.solve_resolution
    );
    // The face is about a fifth of the picture's height: the pull is solved on a grid of its own.
    assert!(d.solve_resolution >= 85, "{d:?}");
    // The prior acts as issue 20 asks, by 40 % (measured 42.2 %, relative Laplacian change 0.95), and
    // boundedly.
    assert!(pull >= 0.4, "{d:?}");
    assert!(d.relative_laplacian_change < 1.0, "{d:?}");
    assert!(with <= 1.5 * without, "{with} against {without}");
}
