//! Identity: the face prior's fit recovers the shape coefficients of a face-space instance given as the rest
//! mesh (the instance path), through the relief stage's report: the mean face gives ~0, a face built with
//! (+2, +2, +2) on the first three components gives ~(2, 2, 2), each within 0.5σ.
//! Skips when `../shared/data/sfm` is absent (the model is non-commercial and never copied here).

use super::common::surrey_space;
use hollowface::face::{Alignment, Expression, FacePrior, FaceSpace};
use hollowface::heightfield::{RasterOptions, rasterize};
use hollowface::math::Vec3;
use hollowface::mesh::{Animation, Mesh, MeshParts, Pose};
use hollowface::relief::{ReliefOptions, make_relief};
use hollowface::solver::PoissonSolver;
use hollowface::weights::{WeightsOptions, solve_weights};

fn expression(fs: &FaceSpace, name: &str) -> Vec<f64> {
    let Some(Expression::Blendshapes(b)) = &fs.expression else { panic!("blendshapes") };
    b.iter().map(|s| if s.name == name { 1.0 } else { 0.0 }).collect()
}

/// The relief stage's fitted coefficients for the face `shape` smiling and frowning (the rest mesh the
/// face space's own instance, placed by its vertices).
fn fitted(fs: &FaceSpace, shape: &[f64]) -> Vec<f64> {
    let to_vec3 = |v: Vec<[f64; 3]>| v.into_iter().map(|p| Vec3::new(p[0], p[1], p[2])).collect::<Vec<_>>();
    let rest = Mesh::new(MeshParts {
        positions: to_vec3(fs.instance(shape, &[]).unwrap()),
        triangles: fs.triangles.clone(),
        ..MeshParts::default()
    })
    .unwrap();
    let poses = ["happiness", "sadness"]
        .iter()
        .map(|n| Pose {
            name: n.to_string(),
            positions: to_vec3(fs.instance(shape, &expression(fs, n)).unwrap()),
        })
        .collect();
    let animation = Animation::new(rest.clone(), poses).unwrap();
    let weights = solve_weights(&animation, &WeightsOptions::default()).unwrap();
    let (field, raster, _) =
        rasterize(&rest, &weights.values, &RasterOptions::default().with_resolution(256)).unwrap();
    let placed = rest.positions().iter().map(|p| [p.x, p.y, p.z - raster.base_z]).collect();
    let mut options = ReliefOptions::default();
    options.prior = Some(FacePrior::new(fs.clone(), 0.2, Alignment::Correspondence(placed)));
    let (_, report) = make_relief(&field, &options, &mut PoissonSolver::new()).unwrap();
    let prior = report.prior.expect("the prior ran");
    assert_eq!(prior.alignment, "correspondence");
    println!(
        "shape {shape:?}: fitted {:.3?}, pulled towards {:.3?}; relative Laplacian change {:.3}",
        prior.coefficients, prior.pulled_coefficients, prior.deform.relative_laplacian_change
    );
    prior.coefficients
}

#[test]
fn the_fit_recovers_the_shape_of_an_instance() {
    let Some(fs) = surrey_space() else { return };
    for shape in [[0.0; 3], [2.0; 3]] {
        let got = fitted(&fs, &shape);
        assert!(got.len() >= 3, "{got:?}");
        for (k, (g, want)) in got.iter().zip(shape).enumerate() {
            assert!((g - want).abs() < 0.5, "coefficient {k}: {g:.3} for {want} (all: {got:?})");
        }
    }
}
