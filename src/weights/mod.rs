//! Motion weights from example poses (DESIGN §4.1; the paper's §4.2, eq. 2), for motions of several parts.
//!
//! Tong, Liu, Zhou and Pan, *Mona Lisa alive: create self-moving objects using hollow-face illusion*.
//! The paper reads each pose as a blend between the rest mesh and one rigid motion (eq. 2, `rigid.rs`).
//! Real animations move several parts at once, are noisy, and are not always rigid, so the stage:
//!
//! 1. splits the motion into the still body plus at most [`WeightsOptions::max_parts`] rigid parts
//!    (`parts.rs`, after Le and Deng's skinning decomposition with rigid bones), each vertex in one part with
//!    `v_ik ≈ v_i + w_i (T_{p(i),k}(v_i) − v_i)`: its `w` is the share of its part's full motion it makes;
//! 2. reads a part whose rigid motion leaves most of its region's displacement unexplained (a facial
//!    expression) by displacement instead: `w_i` is the vertex's largest displacement over the poses,
//!    normalised to the region's largest ([`RegionModel::Displacement`]);
//! 3. regularises the rigid parts' weights on the mesh (`smooth.rs`): a Laplacian term over the edges whose
//!    weight grows with the residual's variance, so noise-free poses stay exact and noisy ones do not make
//!    still vertices move;
//! 4. normalises each rigid part so its most-moving vertices have `w = 1`, and reports the residual per
//!    pose, per vertex and overall, each part's motions (relative to the part it hangs from), and a warning
//!    when the residual is high.

mod parts;
mod rigid;
mod smooth;

pub use rigid::fit_rigid;

use crate::error::{Error, ErrorKind, Result, Warning};
use crate::math::{Mat3, Real, Vec3, angle_axis};
use crate::mesh::Animation;
use parts::Parts;
use rigid::Motion;
use smooth::{Adjacency, DataTerm};

/// Options of [`solve_weights`].
#[non_exhaustive]
#[derive(Clone, Debug)]
pub struct WeightsOptions {
    /// Maximum number of alternation rounds. Default value: [`WeightsOptions::DEFAULT_MAX_ITERATIONS`].
    pub max_iterations: usize,
    /// Stop when the relative residual improves by less than this (relative, unitless) between rounds.
    /// Default value: [`WeightsOptions::DEFAULT_TOLERANCE`].
    pub tolerance: Real,
    /// The most rigid parts that move on their own (the still body not counted), at least 1; 1 is eq. 2 as
    /// the paper states it. Parts are added while each removes at least a fifth of the residual energy left.
    /// Default value: [`WeightsOptions::DEFAULT_MAX_PARTS`].
    pub max_parts: usize,
    /// The weight of the Laplacian term on the weights per unit of residual variance (unitless, `≥ 0`): the
    /// term is `μ Σ_edges (w_i − w_j)²` with `μ = smoothness · σ²`, `σ²` the mean squared residual per
    /// coordinate of the fit without it, so poses that the parts explain exactly are not smoothed. It is the
    /// inverse square of the weight difference expected across an edge. 0 turns the term off.
    /// Default value: [`WeightsOptions::DEFAULT_SMOOTHNESS`].
    pub smoothness: Real,
}

impl WeightsOptions {
    /// Default maximum number of rounds.
    pub const DEFAULT_MAX_ITERATIONS: usize = 200;
    /// Default relative improvement at which to stop.
    pub const DEFAULT_TOLERANCE: Real = 1e-12;
    /// Default most moving parts.
    pub const DEFAULT_MAX_PARTS: usize = 4;
    /// Default smoothness (a weight difference of about 0.1 expected across an edge).
    pub const DEFAULT_SMOOTHNESS: Real = 100.0;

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

    /// Sets the most moving parts.
    pub fn with_max_parts(mut self, n: usize) -> Self {
        self.max_parts = n;
        self
    }

    /// Sets the smoothness of the weights.
    pub fn with_smoothness(mut self, s: Real) -> Self {
        self.smoothness = s;
        self
    }
}

impl Default for WeightsOptions {
    fn default() -> Self {
        WeightsOptions {
            max_iterations: Self::DEFAULT_MAX_ITERATIONS,
            tolerance: Self::DEFAULT_TOLERANCE,
            max_parts: Self::DEFAULT_MAX_PARTS,
            smoothness: Self::DEFAULT_SMOOTHNESS,
        }
    }
}

/// A relative residual above this gives a warning.
pub const WARN_RESIDUAL: Real = 0.1;
/// A vertex whose RMS residual is above this share of the largest vertex motion counts as poorly explained.
pub const POOR_VERTEX_RESIDUAL: Real = 0.1;
/// A rigid part whose fit leaves more than this relative RMS residual of its region's displacement
/// unexplained (most of its motion) is read by displacement instead.
pub const DISPLACEMENT_RESIDUAL: Real = 0.5;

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

impl PoseMotion {
    fn new(name: &str, (r, t): &Motion) -> PoseMotion {
        let (angle, axis) = angle_axis(r);
        PoseMotion {
            name: name.to_string(),
            angle_degrees: angle.to_degrees(),
            axis: [axis.x, axis.y, axis.z],
            translation: [t.x, t.y, t.z],
            rotation: *r,
        }
    }
}

/// How a region's weights were found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RegionModel {
    /// A rigid part: `w` is the share of the part's rigid motion a vertex makes.
    Rigid,
    /// No rigid motion explains the region: `w` is the vertex's largest displacement, normalised.
    Displacement,
}

/// One moving part (a region of vertices) and its motions.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PartReport {
    /// How the region's weights were found.
    pub model: RegionModel,
    /// Vertices in the region (including its still ones, `w ≈ 0`).
    pub vertex_count: usize,
    /// Vertices of the region with `w > 0.5`.
    pub moving_vertex_count: usize,
    /// The part it hangs from (an index into the parts), `None` for the still body.
    pub parent: Option<usize>,
    /// The share of the region's displacement energy its rigid motion explains (1: all).
    pub explained: Real,
    /// The part's motion in each pose, from the rest mesh.
    pub motions: Vec<PoseMotion>,
    /// The part's motion in each pose relative to its parent's (`T_parent⁻¹ ∘ T_part`); the same as
    /// `motions` under the still body.
    pub relative_motions: Vec<PoseMotion>,
}

/// What [`solve_weights`] measured.
#[derive(Clone, Debug, serde::Serialize)]
pub struct WeightsReport {
    /// Alternation rounds, re-assignment rounds and joint refinement iterations done.
    pub iterations: usize,
    /// Relative RMS of the displacement the rigid parts do not explain, `‖d − w(Tv − v)‖ / ‖d‖` over all
    /// poses (displacement regions included, with their rigid fit).
    pub relative_residual: Real,
    /// The same per pose.
    pub pose_residuals: Vec<Real>,
    /// The motions of the main part (the one moving the most vertices), one per pose.
    pub poses: Vec<PoseMotion>,
    /// Every moving part.
    pub parts: Vec<PartReport>,
    /// Vertices with `w > 0.5`.
    pub moving_vertex_count: usize,
    /// Mean weight.
    pub mean_weight: Real,
    /// Vertices whose RMS residual is above [`POOR_VERTEX_RESIDUAL`] of the largest vertex motion.
    pub poorly_explained_vertex_count: usize,
    /// The Laplacian term's weight used, relative to the mean data weight per vertex (0: none).
    pub smoothing: Real,
}

/// Per-vertex weights in [0, 1], the parts, the residuals and the report.
#[derive(Clone, Debug)]
pub struct Weights {
    /// One weight per vertex of the rest mesh.
    pub values: Vec<Real>,
    /// Each vertex's part (an index into the report's parts).
    pub parts: Vec<usize>,
    /// Each vertex's RMS residual over the poses, relative to the largest vertex's RMS motion (0: explained).
    pub residual: Vec<Real>,
    /// The figures of the solve.
    pub report: WeightsReport,
    /// A high residual, with what to try.
    pub warnings: Vec<Warning>,
}

/// Solves the motion weights: the parts and their motions, the model of each region, the regularised
/// weights, and the report.
///
/// Errors when there is no pose, when no vertex moves (the poses equal the rest mesh), or when an option is
/// out of range. Noise-free poses of one rigid motion give eq. 2's exact solution.
pub fn solve_weights(animation: &Animation, options: &WeightsOptions) -> Result<Weights> {
    check_options(options)?;
    let rest = animation.rest().positions();
    let poses = animation.poses();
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
    if total.sqrt() <= 1e-12 * (hi - lo).norm() * (rest.len() as Real).sqrt() {
        return Err(Error::new(
            ErrorKind::InvalidWeights,
            "the poses equal the rest mesh: nothing moves (give poses that differ from the rest mesh, or the weights)",
        ));
    }
    let adjacency = Adjacency::new(rest.len(), animation.rest().triangles());
    let mut parts = parts::segment(rest, &displacement, &adjacency, options);
    let first_residual = parts.residuals(rest, &displacement);
    let (models, explained) = region_models(&parts, &first_residual, &displacement);
    let rigid: Vec<bool> = models.iter().map(|&m| m == RegionModel::Rigid).collect();
    let rigid_fit_w = parts.w.clone();
    displacement_weights(&displacement, &mut parts, &rigid);
    let smoothing = regularise(rest, &displacement, &adjacency, &rigid, &mut parts, &first_residual, options);
    normalise(rest, &displacement, &mut parts, &rigid);
    // The residuals are those of the rigid fit everywhere, the displacement regions' included.
    let mut model = parts.clone();
    for (i, w) in model.w.iter_mut().enumerate() {
        if !rigid[parts.label[i]] {
            *w = rigid_fit_w[i];
        }
    }
    let fit = Fit { parts, model, models, explained, smoothing };
    Ok(finish(animation, &displacement, fit))
}

fn check_options(options: &WeightsOptions) -> Result<()> {
    if options.max_parts == 0 {
        return Err(Error::new(ErrorKind::InvalidOptions, "the most moving parts must be at least 1"));
    }
    if !(options.smoothness.is_finite() && options.smoothness >= 0.0) {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!("the weights' smoothness {} must be 0 or more", options.smoothness),
        ));
    }
    Ok(())
}

/// Each part's model and the share of its region's displacement energy its rigid motion explains.
fn region_models(
    parts: &Parts,
    residual: &[Real],
    displacement: &[Vec<Vec3>],
) -> (Vec<RegionModel>, Vec<Real>) {
    let count = parts.motions.len();
    let (mut left, mut moved) = (vec![0.0; count], vec![0.0; count]);
    for (i, &p) in parts.label.iter().enumerate() {
        left[p] += residual[i];
        moved[p] += displacement.iter().map(|d| d[i].norm_squared()).sum::<Real>();
    }
    let explained: Vec<Real> =
        left.iter().zip(&moved).map(|(&l, &m)| if m > 0.0 { 1.0 - l / m } else { 1.0 }).collect();
    let models = explained
        .iter()
        .map(|&e| {
            if (1.0 - e).max(0.0).sqrt() > DISPLACEMENT_RESIDUAL {
                RegionModel::Displacement
            } else {
                RegionModel::Rigid
            }
        })
        .collect();
    (models, explained)
}

/// The weights of the displacement regions: each vertex's largest displacement over the poses, normalised to
/// the region's largest.
fn displacement_weights(displacement: &[Vec<Vec3>], parts: &mut Parts, rigid: &[bool]) {
    let magnitude = |i: usize| displacement.iter().map(|d| d[i].norm()).fold(0.0, Real::max);
    let mut largest = vec![0.0; rigid.len()];
    for (i, &p) in parts.label.iter().enumerate() {
        largest[p] = Real::max(largest[p], magnitude(i));
    }
    for (i, &p) in parts.label.iter().enumerate() {
        if !rigid[p] {
            parts.w[i] = if largest[p] > 0.0 { magnitude(i) / largest[p] } else { 0.0 };
        }
    }
}

/// Smoothing and refitting rounds.
const SMOOTH_ROUNDS: usize = 3;
/// The bounds of the weights while smoothing, wider than [0, 1]: noise cut at 0 or 1 on one side only would
/// bias the still body up, the plateau of a part down and its motions up (the product `w · motion` is nearly
/// scale-ambiguous). [`plateau_to_one`] then scales the plateau to 1 and clamps the weights to [0, 1].
const SMOOTH_BOUNDS: [Real; 2] = [-1.0, 2.0];
/// The quantile of a part's weights taken as the top of its plateau.
const PLATEAU_QUANTILE: Real = 0.98;
/// The weights above this share of the top count as the plateau.
const PLATEAU_SHARE: Real = 0.85;

/// Scales each rigid part's weights so that its plateau (the mean of its own vertices' weights above
/// [`PLATEAU_SHARE`] of their [`PLATEAU_QUANTILE`] quantile) is 1, and clamps them to [0, 1].
fn plateau_to_one(parts: &mut Parts, rigid: &[bool]) {
    for p in (0..rigid.len()).filter(|&p| rigid[p]) {
        let members = parts.own_members(p);
        let mut w: Vec<Real> = members.iter().map(|&i| parts.w[i]).collect();
        if w.is_empty() {
            continue;
        }
        let k = ((w.len() - 1) as Real * PLATEAU_QUANTILE).round() as usize;
        let top = *w.select_nth_unstable_by(k, Real::total_cmp).1;
        // The plateau: the mean of the weights near the top, so its noise is spread about 1.
        let near: Vec<Real> = w.iter().copied().filter(|&x| x >= PLATEAU_SHARE * top).collect();
        let plateau = near.iter().sum::<Real>() / near.len().max(1) as Real;
        for &i in &members {
            parts.w[i] =
                if plateau > 0.0 { (parts.w[i] / plateau).clamp(0.0, 1.0) } else { parts.w[i].min(1.0) };
        }
    }
}

/// The Laplacian-regularised weights of the rigid regions (the displacement regions held as they are), the
/// rigid parts refitted after each round. Returns `μ` relative to the mean data weight (0 when not smoothed).
fn regularise(
    rest: &[Vec3],
    displacement: &[Vec<Vec3>],
    adjacency: &Adjacency,
    rigid: &[bool],
    parts: &mut Parts,
    residual: &[Real],
    options: &WeightsOptions,
) -> Real {
    let in_rigid: Vec<bool> = parts.label.iter().map(|&p| rigid[p]).collect();
    let count = in_rigid.iter().filter(|&&r| r).count();
    if count == 0 || options.smoothness == 0.0 {
        return 0.0;
    }
    let sigma2: Real = (0..rest.len()).filter(|&i| in_rigid[i]).map(|i| residual[i]).sum::<Real>()
        / (3 * displacement.len() * count) as Real;
    let mu = options.smoothness * sigma2;
    let data = data_terms(rest, displacement, parts);
    let mean_a = (0..rest.len()).filter(|&i| in_rigid[i]).map(|i| data[i].a).sum::<Real>() / count as Real;
    // Poses the parts explain exactly are left as they are.
    if mu.is_nan() || mu <= 1e-9 * mean_a {
        return 0.0;
    }
    let fixed: Vec<bool> = (0..rest.len()).map(|i| !in_rigid[i] || parts.chain[i].is_some()).collect();
    for _ in 0..SMOOTH_ROUNDS {
        let data = data_terms(rest, displacement, parts);
        smooth::smooth_weights(adjacency, &data, (mu, SMOOTH_BOUNDS), &fixed, &mut parts.w);
        plateau_to_one(parts, rigid);
        parts::fit_parts(rest, displacement, parts, rigid);
    }
    mu / mean_a
}

/// Eq. 2's data term of every vertex under its part's motions.
fn data_terms(rest: &[Vec3], displacement: &[Vec<Vec3>], parts: &Parts) -> Vec<DataTerm> {
    (0..rest.len())
        .map(|i| {
            let mut t = DataTerm::default();
            for (d, m) in displacement.iter().zip(&parts.motions[parts.label[i]]) {
                let u = rigid::moved(m, &rest[i]);
                t.a += u.norm_squared();
                t.b += d[i].dot(&u);
            }
            t
        })
        .collect()
}

/// Scales each rigid part's weights so its most-moving vertices have `w = 1`, and refits its motions.
fn normalise(rest: &[Vec3], displacement: &[Vec<Vec3>], parts: &mut Parts, rigid: &[bool]) {
    let mut largest = vec![0.0; rigid.len()];
    for (i, &p) in parts.label.iter().enumerate() {
        if parts.chain[i].is_none() {
            largest[p] = Real::max(largest[p], parts.w[i]);
        }
    }
    let scaled: Vec<bool> =
        (0..rigid.len()).map(|p| rigid[p] && largest[p] > 0.0 && largest[p] < 1.0).collect();
    if !scaled.iter().any(|&s| s) {
        return;
    }
    for (i, &p) in parts.label.iter().enumerate() {
        if scaled[p] && parts.chain[i].is_none() {
            parts.w[i] = (parts.w[i] / largest[p]).min(1.0);
        }
    }
    parts::fit_parts(rest, displacement, parts, &scaled);
}

/// What the solve found, before the report.
struct Fit {
    parts: Parts,
    /// The parts with the rigid fit's weights in the displacement regions, for the residuals.
    model: Parts,
    models: Vec<RegionModel>,
    explained: Vec<Real>,
    smoothing: Real,
}

/// The weights, the relative residuals, the parts' report and the warnings.
fn finish(animation: &Animation, displacement: &[Vec<Vec3>], fit: Fit) -> Weights {
    let Fit { parts, model, models, explained, smoothing } = fit;
    let rest = animation.rest().positions();
    let residual = model.residuals(rest, displacement);
    let n = parts.w.len();
    let largest = (0..n)
        .map(|i| displacement.iter().map(|d| d[i].norm_squared()).sum::<Real>())
        .fold(0.0, Real::max)
        .sqrt();
    let vertex_residual: Vec<Real> =
        residual.iter().map(|&r| if largest > 0.0 { r.sqrt() / largest } else { 0.0 }).collect();
    let pose_residuals = pose_residuals(rest, displacement, &model);
    let total: Real = displacement.iter().flatten().map(|d| d.norm_squared()).sum();
    let relative_residual = (residual.iter().sum::<Real>() / total).sqrt();
    let part_reports = part_reports(animation, &parts, &models, &explained);
    let main = (0..part_reports.len())
        .max_by_key(|&p| (part_reports[p].model == RegionModel::Rigid, part_reports[p].moving_vertex_count))
        .unwrap_or(0);
    let report = WeightsReport {
        iterations: parts.iterations,
        relative_residual,
        pose_residuals,
        poses: part_reports[main].motions.clone(),
        moving_vertex_count: parts.w.iter().filter(|&&x| x > 0.5).count(),
        mean_weight: parts.w.iter().sum::<Real>() / n as Real,
        poorly_explained_vertex_count: vertex_residual.iter().filter(|&&r| r > POOR_VERTEX_RESIDUAL).count(),
        smoothing,
        parts: part_reports,
    };
    let warnings = residual_warnings(&report, &vertex_residual);
    Weights { values: parts.w, parts: parts.label, residual: vertex_residual, report, warnings }
}

/// `‖d_k − model_k‖ / ‖d_k‖` for each pose (0 for a pose that does not move).
fn pose_residuals(rest: &[Vec3], displacement: &[Vec<Vec3>], parts: &Parts) -> Vec<Real> {
    displacement
        .iter()
        .enumerate()
        .map(|(k, d)| {
            let (mut left, mut moved) = (0.0, 0.0);
            for i in 0..rest.len() {
                let model = parts.predicted(&rest[i], i, k);
                left += (d[i] - model).norm_squared();
                moved += d[i].norm_squared();
            }
            if moved > 0.0 { (left / moved).sqrt() } else { 0.0 }
        })
        .collect()
}

/// Each part's counts, parent and motions (absolute and relative to its parent).
fn part_reports(
    animation: &Animation,
    parts: &Parts,
    models: &[RegionModel],
    explained: &[Real],
) -> Vec<PartReport> {
    let parents = &parts.parent;
    let names: Vec<&str> = animation.poses().iter().map(|p| p.name.as_str()).collect();
    let describe = |motions: &[Motion]| -> Vec<PoseMotion> {
        names.iter().zip(motions).map(|(name, m)| PoseMotion::new(name, m)).collect()
    };
    (0..parts.motions.len())
        .map(|p| {
            let relative: Vec<Motion> = match parents[p] {
                None => parts.motions[p].clone(),
                Some(q) => parts.motions[p]
                    .iter()
                    .zip(&parts.motions[q])
                    .map(|((r, t), (rq, tq))| (rq.transpose() * r, rq.transpose() * (t - tq)))
                    .collect(),
            };
            let members = parts.members(p);
            PartReport {
                model: models[p],
                vertex_count: members.len(),
                moving_vertex_count: members.iter().filter(|&&i| parts.w[i] > 0.5).count(),
                parent: parents[p],
                explained: explained[p],
                motions: describe(&parts.motions[p]),
                relative_motions: describe(&relative),
            }
        })
        .collect()
}

/// A warning when the rigid parts leave much of the motion unexplained, naming what to try.
fn residual_warnings(report: &WeightsReport, vertex_residual: &[Real]) -> Vec<Warning> {
    if report.relative_residual <= WARN_RESIDUAL {
        return Vec::new();
    }
    let displaced: usize =
        report.parts.iter().filter(|p| p.model == RegionModel::Displacement).map(|p| p.vertex_count).sum();
    let poor = vertex_residual.iter().filter(|&&r| r > POOR_VERTEX_RESIDUAL).count();
    let what = format!(
        "the rigid parts leave a relative residual of {:.3} of the poses' motion unexplained ({} of {} vertices \
         above {:.0} % of the largest motion, shown in heat_residual.png)",
        report.relative_residual,
        poor,
        vertex_residual.len(),
        100.0 * POOR_VERTEX_RESIDUAL
    );
    let advice = if displaced > 0 {
        format!(
            "{displaced} vertices move in no rigid way (an expression?) and take their weights from how far they \
             move; if the poses should be rigid, check that they keep the rest mesh's vertex order"
        )
    } else {
        format!(
            "if several parts move on their own, raise the most moving parts (--max-parts, now {} found); if the \
             poses are noisy, raise the smoothness (--weight-smoothness); or give the weights (--weights)",
            report.parts.len()
        )
    };
    vec![Warning::new("weights", format!("{what}: {advice}"))]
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
mod tests;
