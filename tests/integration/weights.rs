//! Motion weights (eq. 2) recovered from real poses.

use super::util::shared_data;
use hollowface::io::obj::{load_obj, load_obj_positions};
use hollowface::io::weights::decode_weights;
use hollowface::math::{Vec3, rotation, smoothstep};
use hollowface::mesh::{Animation, Pose};
use hollowface::weights::{PoseMotion, WeightsOptions, solve_weights};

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

/// A deterministic normal sampler (xorshift64* and Box–Muller), so the noisy cases are the same every run.
struct Normal(u64);

impl Normal {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    fn sample(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// The flapping ear of the two-part case: the bunny's back ear above its base, 0 elsewhere.
fn ear_weight(v: &Vec3) -> f64 {
    if v.x > -2.2 { smoothstep(7.6, 8.2, v.y) } else { 0.0 }
}

/// The ear's base, about which it flaps.
const EAR_PIVOT: [f64; 3] = [-0.7, 7.9, -0.8];
/// The ear's flap in each pose, degrees about its own axis, relative to the head.
const EAR_DEGREES: [f64; 3] = [20.0, -15.0, 30.0];

/// The two-part case: the bunny's head turns 10, 20 and 30° while one ear flaps with its own rigid motion
/// (relative to the head, smooth at its base).
fn two_part_bunny() -> (Animation, Vec<f64>, Vec<f64>) {
    let bunny = hollowface::demo::bunny_animation().unwrap();
    let rest = bunny.rest().positions();
    let head: Vec<f64> = rest.iter().map(hollowface::demo::head_weight).collect();
    let ear: Vec<f64> = rest.iter().map(ear_weight).collect();
    let pivot = Vec3::from(EAR_PIVOT);
    let poses = hollowface::demo::ANGLES_DEGREES
        .iter()
        .zip(EAR_DEGREES)
        .map(|(&turn, flap)| {
            let r = rotation(Vec3::new(1.0, 0.0, 0.3), flap.to_radians());
            let flapped: Vec<Vec3> =
                rest.iter().zip(&ear).map(|(v, &e)| v + (r * (v - pivot) + pivot - v) * e).collect();
            let positions: Vec<Vec3> = flapped
                .iter()
                .zip(&head)
                .map(|(q, &h)| hollowface::demo::head_turn(&[*q], &[h], turn)[0])
                .collect();
            Pose { name: format!("turn {turn}°, flap {flap}°"), positions }
        })
        .collect();
    (Animation::new(bunny.rest().clone(), poses).unwrap(), head, ear)
}

/// The part most of `vertices` belong to.
fn majority(parts: &[usize], vertices: impl Iterator<Item = usize>) -> usize {
    let mut count = std::collections::HashMap::new();
    for i in vertices {
        *count.entry(parts[i]).or_insert(0) += 1;
    }
    count.into_iter().max_by_key(|&(_, c)| c).map(|(p, _)| p).unwrap()
}

/// A signed angle about a roughly known axis.
fn signed(m: &PoseMotion, axis: Vec3) -> f64 {
    m.angle_degrees * Vec3::from(m.axis).dot(&axis).signum()
}

#[test]
fn two_parts_the_head_turns_and_an_ear_flaps() {
    let (animation, head, ear) = two_part_bunny();
    let w = solve_weights(&animation, &WeightsOptions::default()).unwrap();
    let off_ear: Vec<usize> = (0..head.len()).filter(|&i| ear[i] == 0.0).collect();
    let on_ear: Vec<usize> = (0..head.len()).filter(|&i| ear[i] >= 0.5).collect();
    let error = rms(
        &off_ear.iter().map(|&i| w.values[i]).collect::<Vec<_>>(),
        &off_ear.iter().map(|&i| head[i]).collect::<Vec<_>>(),
    );
    let lowest_ear = on_ear.iter().map(|&i| w.values[i]).fold(1.0, f64::min);
    println!(
        "two parts: {} parts, off the ear rms {error:.4}, ear min {lowest_ear:.3}, residual {:.2e}, pose residuals {:?}",
        w.report.parts.len(),
        w.report.relative_residual,
        w.report.pose_residuals
    );
    assert!(error <= 0.05, "weights off the ear: rms {error}");
    assert!(lowest_ear >= 0.9, "the ear's weights: lowest {lowest_ear}");
    let head_part = majority(&w.parts, (0..head.len()).filter(|&i| head[i] > 0.99 && ear[i] == 0.0));
    let ear_part = majority(&w.parts, on_ear.iter().copied());
    assert_ne!(head_part, ear_part, "the ear is a part of its own");
    let (head_report, ear_report) = (&w.report.parts[head_part], &w.report.parts[ear_part]);
    assert_eq!(head_report.parent, None, "the head hangs from the still body");
    assert_eq!(ear_report.parent, Some(head_part), "the ear hangs from the head");
    for (k, (&turn, flap)) in hollowface::demo::ANGLES_DEGREES.iter().zip(EAR_DEGREES).enumerate() {
        let head_angle = signed(&head_report.motions[k], Vec3::y());
        let ear_angle = signed(&ear_report.relative_motions[k], Vec3::new(1.0, 0.0, 0.3));
        println!(
            "pose {k}: head {head_angle:.3}° (true {turn}°), ear relative {ear_angle:.3}° (true {flap}°)"
        );
        assert!((head_angle - turn).abs() < 1.0, "head {head_angle} vs {turn}");
        assert!((ear_angle - flap).abs() < 1.0, "ear {ear_angle} vs {flap}");
    }
}

/// The built-in bunny's head turn with Gaussian noise of `share` of the bounding-box diagonal on every pose
/// coordinate.
fn noisy_bunny(share: f64) -> (Animation, Vec<f64>) {
    let bunny = hollowface::demo::bunny_animation().unwrap();
    let (lo, hi) = bunny.rest().bounds();
    let sigma = share * (hi - lo).norm();
    let mut normal = Normal(0x9E37_79B9_7F4A_7C15);
    let poses = bunny
        .poses()
        .iter()
        .map(|p| Pose {
            name: p.name.clone(),
            positions: p
                .positions
                .iter()
                .map(|q| q + Vec3::new(normal.sample(), normal.sample(), normal.sample()) * sigma)
                .collect(),
        })
        .collect();
    let truth = bunny.rest().positions().iter().map(hollowface::demo::head_weight).collect();
    (Animation::new(bunny.rest().clone(), poses).unwrap(), truth)
}

#[test]
fn noisy_poses_keep_still_vertices_still() {
    let (animation, truth) = noisy_bunny(0.005);
    let w = solve_weights(&animation, &WeightsOptions::default()).unwrap();
    let error = rms(&w.values, &truth);
    let still = (0..truth.len()).filter(|&i| truth[i] == 0.0).map(|i| w.values[i]).fold(0.0, f64::max);
    println!(
        "noise 0.5 %: {} parts, rms {error:.4}, still max {still:.3}, smoothing {:.3}, residual {:.3}, angles {:?}",
        w.report.parts.len(),
        w.report.smoothing,
        w.report.relative_residual,
        w.report.poses.iter().map(|p| p.angle_degrees).collect::<Vec<_>>()
    );
    assert!(error <= 0.03, "weights rms {error}");
    assert!(still <= 0.1, "a still vertex at w = {still}");
    for (pose, &angle) in w.report.poses.iter().zip(&hollowface::demo::ANGLES_DEGREES) {
        assert!((pose.angle_degrees - angle).abs() < 1.0, "{}: {} vs {angle}", pose.name, pose.angle_degrees);
    }
}

#[test]
fn a_high_residual_gives_a_warning_naming_what_to_try() {
    // The two-part case with one part allowed: eq. 2's single motion cannot explain the ear.
    let (animation, _, _) = two_part_bunny();
    let w = solve_weights(&animation, &WeightsOptions::default().with_max_parts(1)).unwrap();
    assert!(w.report.relative_residual > 0.1, "residual {}", w.report.relative_residual);
    assert_eq!(w.warnings.len(), 1, "{:?}", w.warnings);
    let message = &w.warnings[0].message;
    assert!(message.contains("--max-parts") && message.contains("heat_residual.png"), "{message}");
    assert!(w.report.poorly_explained_vertex_count > 0);
    // The decomposition explains it: no warning.
    let w = solve_weights(&animation, &WeightsOptions::default()).unwrap();
    assert!(w.warnings.is_empty(), "{:?}", w.warnings);
}

#[test]
fn one_clean_rigid_motion_stays_exact() {
    // The built-in head turn is one rigid motion blended by smooth weights, without noise: the part model
    // must give eq. 2's exact solution (no part added, no smoothing).
    let animation = hollowface::demo::bunny_animation().unwrap();
    let truth: Vec<f64> = animation.rest().positions().iter().map(hollowface::demo::head_weight).collect();
    let w = solve_weights(&animation, &WeightsOptions::default()).unwrap();
    let worst = w.values.iter().zip(&truth).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(worst <= 1e-5, "largest weight error {worst}");
    assert_eq!((w.report.parts.len(), w.report.smoothing), (1, 0.0));
    for (pose, &angle) in w.report.poses.iter().zip(&hollowface::demo::ANGLES_DEGREES) {
        assert!((pose.angle_degrees - angle).abs() <= 1e-4, "{}: {}", pose.name, pose.angle_degrees);
    }
    assert!(w.warnings.is_empty());
}

#[test]
fn the_relief_command_warns_in_report_json_and_writes_the_residual_map() {
    // The two-part case as OBJ files, with one part allowed: the command warns and says what to try.
    let (animation, _, _) = two_part_bunny();
    let tmp = super::util::TempDir::new("weights-warning");
    let rest = animation.rest();
    std::fs::write(tmp.join("rest.obj"), hollowface::io::obj::encode_obj(rest, "rest", None)).unwrap();
    let mut args: Vec<String> =
        ["relief", "--mesh", "rest.obj", "--max-parts", "1", "--resolution", "64", "-o", "out"]
            .iter()
            .map(|s| s.to_string())
            .collect();
    for (k, pose) in animation.poses().iter().enumerate() {
        let mesh = rest.with_positions(pose.positions.clone()).unwrap();
        std::fs::write(
            tmp.join(&format!("pose{k}.obj")),
            hollowface::io::obj::encode_obj(&mesh, "pose", None),
        )
        .unwrap();
        args.extend(["--pose".to_string(), format!("pose{k}.obj")]);
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = super::util::hollowface(tmp.path(), &args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("warning: ") && stderr.contains("--max-parts"), "{stderr}");
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(tmp.join("out/report.json")).unwrap()).unwrap();
    let warnings = report["warnings"].as_array().unwrap();
    assert!(warnings.iter().any(|w| w["message"].as_str().unwrap().contains("--max-parts")), "{warnings:?}");
    assert_eq!(report["weights"]["pose_residuals"].as_array().unwrap().len(), 3);
    assert!(tmp.join("out/heat_residual.png").is_file());
}
