//! Motion weights (eq. 2) recovered from real poses.

use super::util::shared_data;
use hollowface::io::obj::{load_obj, load_obj_positions};
use hollowface::io::weights::decode_weights;
use hollowface::mesh::{Animation, Pose};
use hollowface::weights::{WeightsOptions, solve_weights};

fn rms(a: &[f64], b: &[f64]) -> f64 {
    (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
}

/// Solves the weights of an animation and checks them against the truth and the angles.
fn check(animation: &Animation, truth: &[f64], angles: &[f64]) {
    let w = solve_weights(animation, &WeightsOptions::default()).unwrap();
    let error = rms(&w.values, truth);
    assert!(error < 0.05, "weights rms {error}");
    for (pose, &angle) in w.report.poses.iter().zip(angles) {
        assert!((pose.angle_degrees - angle).abs() < 1.0, "{}: {} vs {angle}", pose.name, pose.angle_degrees);
        assert!(pose.axis[1].abs() > 0.99, "{}: the head turns about the vertical axis", pose.name);
    }
    assert!(w.report.relative_residual < 0.05, "residual {}", w.report.relative_residual);
}

#[test]
fn bunny_fixture_weights_and_angles() {
    let Some(data) = shared_data("bunny_fixture_weights_and_angles") else { return };
    let dir = data.join("bunny");
    let (rest, _) = load_obj(&dir.join("bunny.obj")).unwrap();
    let poses = (1..=3)
        .map(|k| {
            let path = dir.join(format!("head_turn_{k}.obj"));
            Pose { name: path.display().to_string(), positions: load_obj_positions(&path).unwrap() }
        })
        .collect();
    let truth = std::fs::read_to_string(dir.join("head_turn_weights.txt")).unwrap();
    let truth = decode_weights(&truth, "head_turn_weights.txt").unwrap();
    check(&Animation::new(rest, poses).unwrap(), &truth, &[10.0, 20.0, 30.0]);
}

#[test]
fn built_in_demo_weights_and_angles() {
    let animation = hollowface::demo::bunny_animation().unwrap();
    let truth: Vec<f64> = animation.rest().positions().iter().map(hollowface::demo::head_weight).collect();
    check(&animation, &truth, &hollowface::demo::ANGLES_DEGREES);
}

#[test]
fn built_in_demo_matches_the_shared_fixture() {
    let Some(data) = shared_data("built_in_demo_matches_the_shared_fixture") else { return };
    let animation = hollowface::demo::bunny_animation().unwrap();
    let dir = data.join("bunny");
    let fixture = load_obj_positions(&dir.join("head_turn_3.obj")).unwrap();
    let ours = &animation.poses()[2].positions;
    let max = ours.iter().zip(&fixture).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
    // Same pivot, angle and kind of blend; the smooth weights differ slightly.
    assert!(max < 0.5, "largest vertex difference to the fixture's 30° pose: {max}");
}
