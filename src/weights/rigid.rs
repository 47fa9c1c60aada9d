//! One rigid motion per pose (eq. 2 as the paper states it): the weights of one part of the mesh.
//!
//! Each pose `k` is read as a blend between the rest mesh and one rigid motion `T_k = (R_k, t_k)`:
//! `v_ik ≈ v_i + w_i (T_k(v_i) − v_i)` with `0 ≤ w_i ≤ 1`. The weights and motions are found by
//! alternation: with `w` fixed each `T_k` is a weighted Procrustes fit (Kabsch, *A solution for the best
//! rotation to relate two sets of vectors*, 1976), with the `T_k` fixed each `w_i` is a clamped 1-D least
//! squares over the poses. Both steps minimise the same energy, so it never increases. A bounded
//! Levenberg–Marquardt solve over all weights and motions together then removes the alternation's slow
//! drift along the nearly scale-ambiguous product `w · motion`; the weights are normalised so that the
//! most-moving vertices have `w = 1`.

use super::WeightsOptions;
use crate::math::{Mat3, Real, Vec3};
use rayon::prelude::*;

/// Vertices per parallel chunk of the per-vertex work (fixed, so sums are reduced in the same order on any
/// thread count).
const CHUNK: usize = 4096;

/// A rigid motion `x ↦ R x + t`.
pub(crate) type Motion = (Mat3, Vec3);

/// The displacement `T(v) − v` of a point under a motion.
pub(crate) fn moved(m: &Motion, v: &Vec3) -> Vec3 {
    m.0 * v + m.1 - v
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

/// Weights and one motion per pose for a set of points: `rest[i]` and its displacement `displacement[k][i]`
/// in pose `k`.
pub(crate) struct Single {
    /// One weight per point, in [0, 1], the largest 1.
    pub w: Vec<Real>,
    /// One motion per pose.
    pub motions: Vec<Motion>,
    /// Alternation rounds plus joint refinement iterations.
    pub iterations: usize,
}

/// The alternation alone (no joint refinement, the weights not normalised): the seed of the decomposition,
/// and the start of [`refine_single`].
pub(crate) fn alternate(rest: &[Vec3], displacement: &[Vec<Vec3>], options: &WeightsOptions) -> Single {
    let n = rest.len();
    // Start from the displacement magnitude, normalised.
    let mut w: Vec<Real> =
        (0..n).map(|i| displacement.iter().map(|d| d[i].norm()).fold(0.0, Real::max)).collect();
    let max = w.iter().copied().fold(0.0, Real::max);
    if max > 0.0 {
        w.iter_mut().for_each(|x| *x /= max);
    }
    let total: Real = displacement.iter().flatten().map(|d| d.norm_squared()).sum();
    let mut motions = vec![(Mat3::identity(), Vec3::zeros()); displacement.len()];
    let mut previous = Real::INFINITY;
    let mut iterations = 0;
    for round in 0..ALTERNATION_ROUNDS.min(options.max_iterations).max(1) {
        iterations = round + 1;
        fit_motions(rest, displacement, &w, &mut motions);
        w.par_iter_mut().enumerate().with_min_len(CHUNK).for_each(|(i, wi)| {
            *wi = best_weight(rest[i], displacement.iter().map(|d| d[i]), &motions).0;
        });
        let residual = (energy(rest, displacement, &motions, &w) / total).sqrt();
        if previous - residual <= options.tolerance * previous.min(1.0) {
            break;
        }
        previous = residual;
    }
    Single { w, motions, iterations }
}

/// The joint refinement of an alternation's result, then the weights normalised so that the most-moving
/// points have `w = 1`.
pub(crate) fn refine_single(
    rest: &[Vec3],
    displacement: &[Vec<Vec3>],
    single: Single,
    options: &WeightsOptions,
) -> Single {
    let Single { mut w, mut motions, mut iterations } = single;
    iterations += refine_jointly(rest, displacement, &mut w, &mut motions, options);
    let max = w.iter().copied().fold(0.0, Real::max);
    if max > 0.0 && max < 1.0 {
        w.iter_mut().for_each(|x| *x /= max);
        fit_motions(rest, displacement, &w, &mut motions);
    }
    Single { w, motions, iterations }
}

/// The clamped least-squares weight of one point under one motion per pose, and the squared residual it
/// leaves: `min_{w ∈ [0,1]} Σ_k |d_k − w u_k|²`, `u_k = T_k(v) − v`.
pub(crate) fn best_weight(v: Vec3, d: impl Iterator<Item = Vec3>, motions: &[Motion]) -> (Real, Real) {
    let (mut dd, mut du, mut uu) = (0.0, 0.0, 0.0);
    for (d, m) in d.zip(motions) {
        let u = moved(m, &v);
        dd += d.norm_squared();
        du += d.dot(&u);
        uu += u.norm_squared();
    }
    let w = if uu > 0.0 { (du / uu).clamp(0.0, 1.0) } else { 0.0 };
    (w, (dd - 2.0 * w * du + w * w * uu).max(0.0))
}

/// Alternation rounds before the joint refinement.
const ALTERNATION_ROUNDS: usize = 30;

/// One chunk's share of the joint refinement's system: the motions' diagonal blocks and gradients per pose,
/// and the Schur complement's terms.
type ChunkTerms = (
    Vec<nalgebra::Matrix6<Real>>,
    Vec<nalgebra::Vector6<Real>>,
    nalgebra::DMatrix<Real>,
    nalgebra::DVector<Real>,
);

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
    use nalgebra::{DMatrix, DVector, Matrix6, Vector6};
    let n = rest.len();
    let k_count = motions.len();
    let m = 6 * k_count;
    let mut e = energy(rest, displacement, motions, w);
    let mut mu = 1e-6;
    let mut iterations = 0;
    let mut gw = vec![0.0; n];
    let mut dw = vec![0.0; n];
    let mut b_rows = vec![DVector::<Real>::zeros(m); n];
    // A weight at a bound that the gradient pushes outward is held.
    let free = |w: Real, gw: Real| !((w <= 0.0 && gw > 0.0) || (w >= 1.0 && gw < 0.0));
    for _ in 0..options.max_iterations {
        iterations += 1;
        // The per-vertex terms in parallel chunks: the motions' diagonal blocks and gradient, and the Schur
        // complement's rank-one terms `b bᵀ / dw` and `gw b / dw` over the free vertices. The damping scales
        // every `dw` by `1 + μ`, so these are assembled once per iteration and scaled by `1 / (1 + μ)`.
        let w_now: &[Real] = w;
        let partials: Vec<ChunkTerms> = b_rows
            .par_chunks_mut(CHUNK)
            .zip(dw.par_chunks_mut(CHUNK))
            .zip(gw.par_chunks_mut(CHUNK))
            .enumerate()
            .map(|(c, ((b_chunk, dw_chunk), gw_chunk))| {
                let mut ck = vec![Matrix6::<Real>::zeros(); k_count];
                let mut gk = vec![Vector6::<Real>::zeros(); k_count];
                let mut schur = DMatrix::<Real>::zeros(m, m);
                let mut r0 = DVector::<Real>::zeros(m);
                for (o, ((b, dwi), gwi)) in b_chunk.iter_mut().zip(dw_chunk).zip(gw_chunk).enumerate() {
                    let i = c * CHUNK + o;
                    let (v, wi) = (rest[i], w_now[i]);
                    *dwi = 0.0;
                    *gwi = 0.0;
                    b.fill(0.0);
                    for (k, (r, t)) in motions.iter().enumerate() {
                        let a = r * v;
                        let u = a + t - v;
                        let res = displacement[k][i] - u * wi;
                        *dwi += u.norm_squared();
                        *gwi -= u.dot(&res);
                        if wi == 0.0 {
                            // J_θ and b vanish: a still vertex adds nothing to the motions' system.
                            continue;
                        }
                        // J_θ = [w [a]×, −w I] for the residual's three components.
                        let mut j = nalgebra::Matrix3x6::<Real>::zeros();
                        j.fixed_view_mut::<3, 3>(0, 0).copy_from(&(skew(&a) * wi));
                        j.fixed_view_mut::<3, 3>(0, 3).copy_from(&(Mat3::identity() * -wi));
                        ck[k] += j.transpose() * j;
                        gk[k] += j.transpose() * res;
                        b.fixed_rows_mut::<6>(6 * k).copy_from(&(j.transpose() * (-u)));
                    }
                    if free(wi, *gwi) && wi != 0.0 {
                        let d = *dwi + 1e-300;
                        let b: &DVector<Real> = b;
                        schur.ger(-1.0 / d, b, b, 1.0);
                        r0.axpy(*gwi / d, b, 1.0);
                    }
                }
                (ck, gk, schur, r0)
            })
            .collect();
        let mut c = DMatrix::<Real>::zeros(m, m);
        let mut g_theta = DVector::<Real>::zeros(m);
        let mut schur = DMatrix::<Real>::zeros(m, m);
        let mut r0 = DVector::<Real>::zeros(m);
        for (ck, gk, s, r) in &partials {
            for k in 0..k_count {
                let mut block = c.fixed_view_mut::<6, 6>(6 * k, 6 * k);
                block += ck[k];
                let mut rows = g_theta.fixed_rows_mut::<6>(6 * k);
                rows += gk[k];
            }
            schur += s;
            r0 += r;
        }
        let mut improved = false;
        while mu < 1e12 {
            let scale = 1.0 / (1.0 + mu);
            let mut s = &c + &schur * scale;
            let rhs = -&g_theta + &r0 * scale;
            for i in 0..m {
                s[(i, i)] += mu * (1.0 + c[(i, i)]);
            }
            let Some(delta) = s.cholesky().map(|ch| ch.solve(&rhs)) else {
                mu *= 10.0;
                continue;
            };
            let new_w: Vec<Real> = (0..n)
                .into_par_iter()
                .with_min_len(CHUNK)
                .map(|i| {
                    if free(w[i], gw[i]) && dw[i] > 0.0 {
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
            let new_e = energy(rest, displacement, &new_motions, &new_w);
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

/// Fits each pose's rigid motion with the weights fixed: Kabsch from `v_i` to `v_i + d_ik / w_i` with weights
/// `w_i²`, which is the same energy. A pose whose points all have `w = 0` keeps its motion.
pub(crate) fn fit_motions(rest: &[Vec3], displacement: &[Vec<Vec3>], w: &[Real], motions: &mut [Motion]) {
    let omega: Vec<Real> = w.iter().map(|&w| if w > 1e-6 { w * w } else { 0.0 }).collect();
    for (d, motion) in displacement.iter().zip(motions.iter_mut()) {
        let targets: Vec<Vec3> =
            rest.iter().zip(d).zip(w).map(|((v, d), &w)| if w > 1e-6 { v + d / w } else { *v }).collect();
        if let Some(m) = fit_rigid(rest, &targets, &omega) {
            *motion = m;
        }
    }
}

/// `Σ_ik |d_ik − w_i (T_k(v_i) − v_i)|²`.
pub(crate) fn energy(rest: &[Vec3], displacement: &[Vec<Vec3>], motions: &[Motion], w: &[Real]) -> Real {
    let sums: Vec<Real> = (0..rest.len().div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut e = 0.0;
            for (d, m) in displacement.iter().zip(motions) {
                for i in c * CHUNK..((c + 1) * CHUNK).min(rest.len()) {
                    e += (d[i] - moved(m, &rest[i]) * w[i]).norm_squared();
                }
            }
            e
        })
        .collect();
    sums.iter().sum()
}
