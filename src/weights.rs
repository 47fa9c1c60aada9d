//! Motion weights from example poses (DESIGN §4.1; the paper's §4.2, eq. 2).
//!
//! Tong, Liu, Zhou and Pan, *Mona Lisa alive: create self-moving objects using hollow-face illusion*.
//! Each pose `k` is read as a blend between the rest mesh and one rigid motion `T_k = (R_k, t_k)`:
//! `v_ik ≈ v_i + w_i (T_k(v_i) − v_i)` with `0 ≤ w_i ≤ 1`. The weights and motions are found by
//! alternation: with `w` fixed each `T_k` is a weighted Procrustes fit (Kabsch, *A solution for the best
//! rotation to relate two sets of vectors*, 1976), with the `T_k` fixed each `w_i` is a clamped 1-D least
//! squares over the poses. Both steps minimise the same energy, so it never increases.
//! The product `w · motion` is nearly scale-ambiguous; the weights are normalised so that the most-moving
//! vertices have `w = 1`.

use crate::error::{Error, ErrorKind, Result};
use crate::math::{Mat3, Real, Vec3, angle_axis};
use crate::mesh::Animation;

/// Options of [`solve_weights`].
#[non_exhaustive]
#[derive(Clone, Debug)]
pub struct WeightsOptions {
    /// Maximum number of alternation rounds. Default value: [`WeightsOptions::DEFAULT_MAX_ITERATIONS`].
    pub max_iterations: usize,
    /// Stop when the relative residual improves by less than this (relative, unitless) between rounds.
    /// Default value: [`WeightsOptions::DEFAULT_TOLERANCE`].
    pub tolerance: Real,
}

impl WeightsOptions {
    /// Default maximum number of rounds.
    pub const DEFAULT_MAX_ITERATIONS: usize = 200;
    /// Default relative improvement at which to stop.
    pub const DEFAULT_TOLERANCE: Real = 1e-12;

    /// Sets the maximum number of rounds.
    pub fn with_max_iterations(mut self, n: usize) -> Self {
        self.max_iterations = n;
        self
    }

    /// Sets the stopping tolerance.
    pub fn with_tolerance(mut self, t: Real) -> Self {
        self.tolerance = t;
        self
    }
}

impl Default for WeightsOptions {
    fn default() -> Self {
        WeightsOptions { max_iterations: Self::DEFAULT_MAX_ITERATIONS, tolerance: Self::DEFAULT_TOLERANCE }
    }
}

/// The rigid motion fitted to one pose.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PoseMotion {
    /// The pose's name.
    pub name: String,
    /// Rotation angle in degrees, in [0, 180].
    pub angle_degrees: Real,
    /// Unit rotation axis (right-hand rule), in the mesh's frame.
    pub axis: [Real; 3],
    /// Translation, in the mesh's units.
    pub translation: [Real; 3],
    /// The rotation matrix, row-major.
    #[serde(skip)]
    pub rotation: Mat3,
}

/// What [`solve_weights`] measured.
#[derive(Clone, Debug, serde::Serialize)]
pub struct WeightsReport {
    /// Alternation rounds plus joint refinement iterations done.
    pub iterations: usize,
    /// Relative RMS of the displacement the model does not explain: `‖d − w(Tv − v)‖ / ‖d‖` over all poses.
    pub relative_residual: Real,
    /// One motion per pose.
    pub poses: Vec<PoseMotion>,
    /// Vertices with `w > 0.5`.
    pub moving_vertex_count: usize,
    /// Mean weight.
    pub mean_weight: Real,
}

/// Per-vertex weights in [0, 1] and the report.
#[derive(Clone, Debug)]
pub struct Weights {
    /// One weight per vertex of the rest mesh.
    pub values: Vec<Real>,
    /// The figures of the solve.
    pub report: WeightsReport,
}

/// Weighted Kabsch: the rigid `(R, t)` minimising `Σ ω_i |R x_i + t − y_i|²`, or `None` if all weights are 0.
pub fn fit_rigid(x: &[Vec3], y: &[Vec3], weight: &[Real]) -> Option<(Mat3, Vec3)> {
    let total: Real = weight.iter().sum();
    if total <= 0.0 {
        return None;
    }
    let mut cx = Vec3::zeros();
    let mut cy = Vec3::zeros();
    for ((a, b), &w) in x.iter().zip(y).zip(weight) {
        cx += a * w;
        cy += b * w;
    }
    cx /= total;
    cy /= total;
    let mut h = Mat3::zeros();
    for ((a, b), &w) in x.iter().zip(y).zip(weight) {
        if w > 0.0 {
            h += (a - cx) * ((b - cy).transpose()) * w;
        }
    }
    let svd = h.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let d = (v_t.transpose() * u.transpose()).determinant().signum();
    let r = v_t.transpose()
        * Mat3::from_diagonal(&Vec3::new(1.0, 1.0, if d < 0.0 { -1.0 } else { 1.0 }))
        * u.transpose();
    Some((r, cy - r * cx))
}

/// Solves eq. 2 for the weights and one rigid motion per pose.
///
/// Errors when there is no pose or when no vertex moves (the poses equal the rest mesh).
pub fn solve_weights(animation: &Animation, options: &WeightsOptions) -> Result<Weights> {
    let rest = animation.rest().positions();
    let poses = animation.poses();
    let n = rest.len();
    if poses.is_empty() {
        return Err(Error::new(
            ErrorKind::InvalidWeights,
            "no poses given: pass at least one pose, or the weights",
        ));
    }
    let displacement: Vec<Vec<Vec3>> =
        poses.iter().map(|p| p.positions.iter().zip(rest).map(|(q, v)| q - v).collect()).collect();
    let total: Real = displacement.iter().flatten().map(|d| d.norm_squared()).sum();
    let (lo, hi) = animation.rest().bounds();
    let size = (hi - lo).norm();
    if total.sqrt() <= 1e-12 * size * (n as Real).sqrt() {
        return Err(Error::new(
            ErrorKind::InvalidWeights,
            "the poses equal the rest mesh: nothing moves (give poses that differ from the rest mesh, or the weights)",
        ));
    }
    // Start from the displacement magnitude, normalised.
    let mut w: Vec<Real> =
        (0..n).map(|i| displacement.iter().map(|d| d[i].norm()).fold(0.0, Real::max)).collect();
    let max = w.iter().copied().fold(0.0, Real::max);
    w.iter_mut().for_each(|x| *x /= max);

    let mut motions = vec![(Mat3::identity(), Vec3::zeros()); poses.len()];
    let mut previous = Real::INFINITY;
    let mut iterations = 0;
    let mut targets = vec![Vec3::zeros(); n];
    let mut omega = vec![0.0; n];
    for round in 0..ALTERNATION_ROUNDS.min(options.max_iterations).max(1) {
        iterations = round + 1;
        fit_motions(rest, poses, &w, &mut motions, &mut targets, &mut omega);
        // Weights: clamped 1-D least squares over the poses.
        for i in 0..n {
            let (mut num, mut den) = (0.0, 0.0);
            for (k, (r, t)) in motions.iter().enumerate() {
                let u = r * rest[i] + t - rest[i];
                num += displacement[k][i].dot(&u);
                den += u.norm_squared();
            }
            w[i] = if den > 0.0 { (num / den).clamp(0.0, 1.0) } else { 0.0 };
        }
        let residual = relative_residual(rest, &displacement, &motions, &w, total);
        if previous - residual <= options.tolerance * previous.min(1.0) {
            break;
        }
        previous = residual;
    }
    // The alternation converges slowly along the coupled directions; finish with a joint, bounded
    // Levenberg–Marquardt solve over all weights and motions.
    iterations += refine_jointly(rest, &displacement, &mut w, &mut motions, options);
    let mut residual = relative_residual(rest, &displacement, &motions, &w, total);
    // Normalise: the most-moving vertices have w = 1.
    let max = w.iter().copied().fold(0.0, Real::max);
    if max > 0.0 && max < 1.0 {
        w.iter_mut().for_each(|x| *x /= max);
        fit_motions(rest, poses, &w, &mut motions, &mut targets, &mut omega);
        residual = relative_residual(rest, &displacement, &motions, &w, total);
    }
    let report = WeightsReport {
        iterations,
        relative_residual: residual,
        poses: poses
            .iter()
            .zip(&motions)
            .map(|(p, (r, t))| {
                let (angle, axis) = angle_axis(r);
                PoseMotion {
                    name: p.name.clone(),
                    angle_degrees: angle.to_degrees(),
                    axis: [axis.x, axis.y, axis.z],
                    translation: [t.x, t.y, t.z],
                    rotation: *r,
                }
            })
            .collect(),
        moving_vertex_count: w.iter().filter(|&&x| x > 0.5).count(),
        mean_weight: w.iter().sum::<Real>() / n as Real,
    };
    Ok(Weights { values: w, report })
}

/// Alternation rounds before the joint refinement.
const ALTERNATION_ROUNDS: usize = 30;

fn skew(a: &Vec3) -> Mat3 {
    Mat3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// Bounded Levenberg–Marquardt on `E = Σ_ik |d_ik − w_i (R_k v_i + t_k − v_i)|²` over `w ∈ [0, 1]ⁿ` and the
/// motions (rotations updated as `exp(ω) R`). The weights are eliminated per vertex (their block is
/// diagonal), leaving a dense `6K × 6K` system for the motions; weights at a bound that the gradient pushes
/// outward are held. Returns the number of iterations.
fn refine_jointly(
    rest: &[Vec3],
    displacement: &[Vec<Vec3>],
    w: &mut [Real],
    motions: &mut [(Mat3, Vec3)],
    options: &WeightsOptions,
) -> usize {
    use nalgebra::{DMatrix, DVector, Vector6};
    let n = rest.len();
    let k_count = motions.len();
    let m = 6 * k_count;
    let energy = |w: &[Real], motions: &[(Mat3, Vec3)]| -> Real {
        let mut e = 0.0;
        for (d, (r, t)) in displacement.iter().zip(motions) {
            for i in 0..n {
                e += (d[i] - (r * rest[i] + t - rest[i]) * w[i]).norm_squared();
            }
        }
        e
    };
    let mut e = energy(w, motions);
    let mut mu = 1e-6;
    let mut iterations = 0;
    let mut gw = vec![0.0; n];
    let mut dw = vec![0.0; n];
    let mut b_rows = vec![DVector::<Real>::zeros(m); n];
    for _ in 0..options.max_iterations {
        iterations += 1;
        let mut c = DMatrix::<Real>::zeros(m, m);
        let mut g_theta = DVector::<Real>::zeros(m);
        for i in 0..n {
            gw[i] = 0.0;
            dw[i] = 0.0;
            b_rows[i].fill(0.0);
        }
        for (k, (r, t)) in motions.iter().enumerate() {
            let mut ck = nalgebra::Matrix6::<Real>::zeros();
            let mut gk = Vector6::<Real>::zeros();
            for i in 0..n {
                let a = r * rest[i];
                let u = a + t - rest[i];
                let res = displacement[k][i] - u * w[i];
                dw[i] += u.norm_squared();
                gw[i] -= u.dot(&res);
                // J_θ = [w [a]×, −w I] for the residual's three components.
                let mut j = nalgebra::Matrix3x6::<Real>::zeros();
                j.fixed_view_mut::<3, 3>(0, 0).copy_from(&(skew(&a) * w[i]));
                j.fixed_view_mut::<3, 3>(0, 3).copy_from(&(Mat3::identity() * -w[i]));
                ck += j.transpose() * j;
                gk += j.transpose() * res;
                let b = j.transpose() * (-u);
                b_rows[i].fixed_rows_mut::<6>(6 * k).copy_from(&b);
            }
            c.fixed_view_mut::<6, 6>(6 * k, 6 * k).copy_from(&ck);
            g_theta.fixed_rows_mut::<6>(6 * k).copy_from(&gk);
        }
        let mut improved = false;
        while mu < 1e12 {
            let mut s = c.clone();
            let mut rhs = -g_theta.clone();
            for i in 0..m {
                s[(i, i)] += mu * (1.0 + c[(i, i)]);
            }
            let free = |i: usize| !((w[i] <= 0.0 && gw[i] > 0.0) || (w[i] >= 1.0 && gw[i] < 0.0));
            for i in 0..n {
                if free(i) {
                    let d = dw[i] * (1.0 + mu) + 1e-300;
                    s -= &b_rows[i] * b_rows[i].transpose() / d;
                    rhs += &b_rows[i] * (gw[i] / d);
                }
            }
            let Some(delta) = s.clone().cholesky().map(|ch| ch.solve(&rhs)) else {
                mu *= 10.0;
                continue;
            };
            let new_w: Vec<Real> = (0..n)
                .map(|i| {
                    if free(i) && dw[i] > 0.0 {
                        let d = dw[i] * (1.0 + mu);
                        (w[i] - (gw[i] + b_rows[i].dot(&delta)) / d).clamp(0.0, 1.0)
                    } else {
                        w[i]
                    }
                })
                .collect();
            let new_motions: Vec<(Mat3, Vec3)> = motions
                .iter()
                .enumerate()
                .map(|(k, (r, t))| {
                    let omega = Vec3::new(delta[6 * k], delta[6 * k + 1], delta[6 * k + 2]);
                    let step = nalgebra::Rotation3::new(omega);
                    (step.matrix() * r, t + Vec3::new(delta[6 * k + 3], delta[6 * k + 4], delta[6 * k + 5]))
                })
                .collect();
            let new_e = energy(&new_w, &new_motions);
            if new_e < e {
                let gain = (e - new_e) / e.max(Real::MIN_POSITIVE);
                w.copy_from_slice(&new_w);
                motions.copy_from_slice(&new_motions);
                e = new_e;
                mu = (mu / 3.0).max(1e-12);
                improved = gain > options.tolerance;
                break;
            }
            mu *= 4.0;
        }
        if !improved {
            break;
        }
    }
    iterations
}

/// Fits each pose's rigid motion with the weights fixed: Kabsch from `v_i` to `(v_ik − (1 − w_i) v_i) / w_i`
/// with weights `w_i²`, which is the same energy.
fn fit_motions(
    rest: &[Vec3],
    poses: &[crate::mesh::Pose],
    w: &[Real],
    motions: &mut [(Mat3, Vec3)],
    targets: &mut [Vec3],
    omega: &mut [Real],
) {
    for (k, pose) in poses.iter().enumerate() {
        for i in 0..rest.len() {
            if w[i] > 1e-6 {
                targets[i] = (pose.positions[i] - rest[i] * (1.0 - w[i])) / w[i];
                omega[i] = w[i] * w[i];
            } else {
                targets[i] = rest[i];
                omega[i] = 0.0;
            }
        }
        if let Some(m) = fit_rigid(rest, targets, omega) {
            motions[k] = m;
        }
    }
}

fn relative_residual(
    rest: &[Vec3],
    displacement: &[Vec<Vec3>],
    motions: &[(Mat3, Vec3)],
    w: &[Real],
    total: Real,
) -> Real {
    let mut e = 0.0;
    for (d, (r, t)) in displacement.iter().zip(motions) {
        for i in 0..rest.len() {
            e += (d[i] - (r * rest[i] + t - rest[i]) * w[i]).norm_squared();
        }
    }
    (e / total).sqrt()
}

/// Checks weights given directly (one per vertex, each in [0, 1]); `name` names their source in messages.
pub fn check_weights(values: &[Real], vertex_count: usize, name: &str) -> Result<()> {
    if values.len() != vertex_count {
        return Err(Error::new(
            ErrorKind::InvalidWeights,
            format!(
                "{name}: {} weights for a mesh of {vertex_count} vertices (one weight per vertex, in vertex order)",
                values.len()
            ),
        ));
    }
    if let Some(i) = values.iter().position(|w| !(0.0..=1.0).contains(w)) {
        return Err(Error::new(
            ErrorKind::InvalidWeights,
            format!("{name}: weight {} of vertex {} is outside [0, 1]", values[i], i + 1),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rotation;
    use crate::mesh::{Mesh, MeshParts, Pose};

    // A 6 × 6 × 3 point block: the left part is fixed, the right part turns, with a smooth band between.
    fn block() -> (Vec<Vec3>, Vec<Real>) {
        let mut p = Vec::new();
        let mut w = Vec::new();
        for i in 0..6 {
            for j in 0..6 {
                for k in 0..3 {
                    let v = Vec3::new(i as Real, j as Real * 0.7, k as Real * 0.5);
                    w.push(crate::math::smoothstep(1.5, 3.5, v.x));
                    p.push(v);
                }
            }
        }
        (p, w)
    }

    fn check(angles: &[Real]) {
        let (rest, truth) = block();
        let triangles = vec![[0, 1, 6 * 3]];
        let mesh = Mesh::new(MeshParts { positions: rest.clone(), triangles, ..Default::default() }).unwrap();
        let pivot = Vec3::new(3.0, 1.0, 0.5);
        let poses = angles
            .iter()
            .map(|&a| {
                let r = rotation(Vec3::new(0.1, 1.0, 0.2), a.to_radians());
                let positions =
                    rest.iter().zip(&truth).map(|(v, &w)| v + (r * (v - pivot) + pivot - v) * w).collect();
                Pose { name: format!("{a}"), positions }
            })
            .collect();
        let weights =
            solve_weights(&Animation::new(mesh, poses).unwrap(), &WeightsOptions::default()).unwrap();
        let rms = (weights.values.iter().zip(&truth).map(|(a, b)| (a - b).powi(2)).sum::<Real>()
            / truth.len() as Real)
            .sqrt();
        assert!(rms < 1e-3, "weights rms {rms}");
        for (m, &a) in weights.report.poses.iter().zip(angles) {
            // The reported angle is in [0, 180] with the axis carrying the sign.
            let signed = m.angle_degrees * m.axis[1].signum();
            assert!((signed - a).abs() < 0.05, "angle {signed} vs {a}");
        }
        assert!(weights.report.relative_residual < 1e-3, "{}", weights.report.relative_residual);
    }

    #[test]
    fn recovers_synthetic_weights_and_angles() {
        check(&[10.0, 20.0, 30.0]);
        check(&[-15.0]);
    }

    #[test]
    fn kabsch_recovers_rotation() {
        let x: Vec<Vec3> =
            (0..10).map(|i| Vec3::new(i as Real, (i * i % 7) as Real, (i % 3) as Real)).collect();
        let r = rotation(Vec3::new(1.0, 2.0, 3.0), 0.4);
        let t = Vec3::new(1.0, -2.0, 0.5);
        let y: Vec<Vec3> = x.iter().map(|p| r * p + t).collect();
        let (r2, t2) = fit_rigid(&x, &y, &[1.0; 10]).unwrap();
        assert!((r2 - r).norm() < 1e-10 && (t2 - t).norm() < 1e-9);
    }

    #[test]
    fn still_poses_are_an_error() {
        let (rest, _) = block();
        let mesh = Mesh::new(MeshParts {
            positions: rest.clone(),
            triangles: vec![[0, 1, 18]],
            ..Default::default()
        })
        .unwrap();
        let anim = Animation::new(mesh, vec![Pose { name: "p".into(), positions: rest }]).unwrap();
        let err = solve_weights(&anim, &WeightsOptions::default()).unwrap_err();
        assert!(err.to_string().contains("nothing moves"));
    }

    #[test]
    fn given_weights_are_checked() {
        assert!(check_weights(&[0.0, 1.0], 2, "w.txt").is_ok());
        assert!(
            check_weights(&[0.0], 2, "w.txt").unwrap_err().to_string().contains("1 weights for a mesh of 2")
        );
        assert!(check_weights(&[0.0, 1.5], 2, "w.txt").unwrap_err().to_string().contains("vertex 2"));
    }
}
