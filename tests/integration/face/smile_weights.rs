//! The motion weights of a facial expression (the Surrey smile: the model's mean as the rest mesh, mean +
//! happiness and mean + sadness as the poses), which no rigid part explains: the weights come from the
//! displacement, so the mouth corners move and the forehead stays nearly still. Skips when
//! `../shared/data/sfm` is absent (the model is non-commercial and never copied here).

use super::common::surrey_space;
use hollowface::face::Expression;
use hollowface::math::Vec3;
use hollowface::mesh::{Animation, Mesh, MeshParts, Pose};
use hollowface::weights::{RegionModel, WeightsOptions, solve_weights};

/// The SFM vertices of the mouth corners (iBUG 49 and 55) and the eyebrows (iBUG 18 to 27).
const MOUTH_CORNERS: [usize; 2] = [398, 812];
const EYEBROWS: [usize; 10] = [225, 229, 233, 2086, 157, 590, 2091, 666, 662, 658];

#[test]
fn the_smile_moves_the_mouth_corners_and_not_the_forehead() {
    let Some(fs) = surrey_space() else { return };
    let to_vec3 = |v: Vec<[f64; 3]>| v.into_iter().map(|p| Vec3::new(p[0], p[1], p[2])).collect::<Vec<_>>();
    let Some(Expression::Blendshapes(shapes)) = &fs.expression else { panic!("blendshapes") };
    let only = |name: &str| shapes.iter().map(|s| if s.name == name { 1.0 } else { 0.0 }).collect::<Vec<_>>();
    let mean = to_vec3(fs.instance(&[], &[]).unwrap());
    let rest = Mesh::new(MeshParts {
        positions: mean.clone(),
        triangles: fs.triangles.clone(),
        ..MeshParts::default()
    })
    .unwrap();
    let poses = ["happiness", "sadness"]
        .iter()
        .map(|n| Pose { name: n.to_string(), positions: to_vec3(fs.instance(&[], &only(n)).unwrap()) })
        .collect();
    let w = solve_weights(&Animation::new(rest, poses).unwrap(), &WeightsOptions::default()).unwrap();
    let corners = MOUTH_CORNERS.map(|i| w.values[i]);
    // The forehead: above the eyebrows by 10 mm, between their outer corners.
    let top = EYEBROWS.iter().map(|&i| mean[i].y).fold(f64::MIN, f64::max) + 10.0;
    let (left, right) = (mean[225].x.min(mean[658].x), mean[225].x.max(mean[658].x));
    let forehead: Vec<f64> = (0..mean.len())
        .filter(|&i| mean[i].y > top && (left..right).contains(&mean[i].x))
        .map(|i| w.values[i])
        .collect();
    let forehead_mean = forehead.iter().sum::<f64>() / forehead.len() as f64;
    let models: Vec<_> = w
        .report
        .parts
        .iter()
        .map(|p| (p.model, p.vertex_count, p.moving_vertex_count, p.explained))
        .collect();
    println!(
        "smile: corners {corners:?}, forehead mean {forehead_mean:.3} over {} vertices, models {models:?}, residual {:.3}, warnings {:?}",
        forehead.len(),
        w.report.relative_residual,
        w.warnings
    );
    assert!(forehead.len() > 50, "the forehead has {} vertices", forehead.len());
    for (c, i) in corners.iter().zip(MOUTH_CORNERS) {
        assert!(*c >= 0.8, "mouth corner {i}: w = {c}");
        assert_eq!(w.report.parts[w.parts[i]].model, RegionModel::Displacement, "mouth corner {i}'s region");
    }
    assert!(forehead_mean <= 0.25 * corners[0].min(corners[1]), "forehead mean {forehead_mean}");
    assert!(!w.warnings.is_empty(), "a smile is not rigid: the report says so");
}
