//! Several moving parts: each pose explained by the still body plus a few rigid parts.
//!
//! After Le and Deng, *Smooth skinning decomposition with rigid bones* (SIGGRAPH Asia 2012), with hard
//! assignments: every vertex belongs to one part and blends between the rest and that part's rigid motion,
//! `v_ik ≈ v_i + w_i (T_{p(i),k}(v_i) − v_i)`, so the still body is `w = 0` in any part. Starting from eq. 2's
//! single part, a part is added where the residual is highest (its motions fitted by Kabsch to the seed
//! region around that vertex), the vertices are re-assigned to the part that explains them best and each
//! part's motions refitted, until the labels settle. A new part is kept only if it removes a good share of
//! the energy (so noise does not grow parts) and it moves enough vertices; parts left with too few are
//! dropped. Each part is finally solved exactly by eq. 2 on its own vertices.

use super::WeightsOptions;
use super::rigid::{Motion, Single, alternate, best_weight, fit_motions, fit_rigid, moved, refine_single};
use super::smooth::Adjacency;
use crate::math::{Real, Vec3};

/// The parts, their motions and each vertex's part and weight.
#[derive(Clone, Debug)]
pub(crate) struct Parts {
    /// `motions[p][k]`: part `p`'s motion in pose `k`.
    pub motions: Vec<Vec<Motion>>,
    /// Each vertex's part.
    pub label: Vec<usize>,
    /// Each vertex's weight in its part, in [0, 1].
    pub w: Vec<Real>,
    /// For a vertex between a part and the part it hangs from (an ear's base on the head): `Some(s)`, it
    /// makes its parent's whole motion and the share `s` of the part's own, and its weight is 1.
    pub chain: Vec<Option<Real>>,
    /// Each part's parent (see [`hierarchy`]).
    pub parent: Vec<Option<usize>>,
    /// Iterations of the solves, for the report.
    pub iterations: usize,
}

/// A new part must remove at least this share of the energy left to be kept.
pub(crate) const MIN_GAIN: Real = 0.2;
/// Parts are added only while the relative residual is above this.
pub(crate) const ADD_RESIDUAL: Real = 1e-3;
/// The whole mesh's alternation, before its joint refinement, seeds parts only above this relative residual.
const SEED_RESIDUAL: Real = 0.02;
/// A new part must explain its own region to this relative RMS residual.
pub(crate) const NEW_PART_RESIDUAL: Real = 0.2;
/// Re-assignment rounds of a candidate decomposition, at most.
const SETTLE_ROUNDS: usize = 30;

impl Parts {
    /// The displacement the parts give vertex `i` (at `v`) in pose `k`.
    pub fn predicted(&self, v: &Vec3, i: usize, k: usize) -> Vec3 {
        let p = self.label[i];
        let own = moved(&self.motions[p][k], v);
        match (self.chain[i], self.parent.get(p).copied().flatten()) {
            (Some(s), Some(q)) => {
                let parent = moved(&self.motions[q][k], v);
                parent + (own - parent) * s
            }
            _ => own * self.w[i],
        }
    }

    /// The squared residual of every vertex, summed over the poses.
    pub fn residuals(&self, rest: &[Vec3], displacement: &[Vec<Vec3>]) -> Vec<Real> {
        (0..rest.len())
            .map(|i| {
                let v = &rest[i];
                displacement
                    .iter()
                    .enumerate()
                    .map(|(k, d)| (d[i] - self.predicted(v, i, k)).norm_squared())
                    .sum()
            })
            .collect()
    }

    /// The vertices of part `p`.
    pub fn members(&self, p: usize) -> Vec<usize> {
        (0..self.label.len()).filter(|&i| self.label[i] == p).collect()
    }

    /// The vertices of part `p` that blend between the rest and its motion (not chained to its parent).
    pub fn own_members(&self, p: usize) -> Vec<usize> {
        (0..self.label.len()).filter(|&i| self.label[i] == p && self.chain[i].is_none()).collect()
    }
}

/// The smallest number of vertices at `w > 0.5` a part must move.
fn min_part_vertices(n: usize) -> usize {
    (n / 200).max(4)
}

/// Splits the motion into at most `options.max_parts` rigid parts.
pub(crate) fn segment(
    rest: &[Vec3],
    displacement: &[Vec<Vec3>],
    adjacency: &Adjacency,
    options: &WeightsOptions,
) -> Parts {
    // The whole mesh's alternation seeds the decomposition; its joint refinement is done only if the mesh
    // stays one part (the parts are each solved exactly afterwards).
    let one_part = |s: Single| Parts {
        motions: vec![s.motions],
        label: vec![0; rest.len()],
        w: s.w,
        chain: vec![None; rest.len()],
        parent: vec![None],
        iterations: s.iterations,
    };
    let single = alternate(rest, displacement, options);
    let (mut parts, mut unrefined) = if options.max_parts == 1 {
        (one_part(refine_single(rest, displacement, single, options)), None)
    } else {
        let copy =
            Single { w: single.w.clone(), motions: single.motions.clone(), iterations: single.iterations };
        (one_part(copy), Some(single))
    };
    let total: Real = displacement.iter().flatten().map(|d| d.norm_squared()).sum();
    let mut energy: Real = parts.residuals(rest, displacement).iter().sum();
    loop {
        let mut added = false;
        // The alternation alone seeds a part only where it leaves much unexplained (not its slow drift).
        let limit = if unrefined.is_some() { SEED_RESIDUAL } else { ADD_RESIDUAL };
        if parts.motions.len() < options.max_parts && energy > limit * limit * total {
            let residual = parts.residuals(rest, displacement);
            if let Some(seed) = seed_motions(rest, displacement, adjacency, &residual) {
                let mut candidate = parts.clone();
                candidate.motions.push(seed);
                settle(rest, displacement, &mut candidate);
                let candidate_energy: Real = candidate.residuals(rest, displacement).iter().sum();
                if candidate.motions.len() > parts.motions.len()
                    && candidate_energy <= (1.0 - MIN_GAIN) * energy
                    && newest_is_rigid(&candidate, rest, displacement)
                {
                    parts = candidate;
                    energy = candidate_energy;
                    unrefined = None;
                    added = true;
                }
            }
        }
        if added {
            continue;
        }
        // No part added to the whole mesh's alternation: refine it jointly (eq. 2 exactly) and try again.
        match unrefined.take() {
            Some(s) => {
                parts = one_part(refine_single(rest, displacement, s, options));
                energy = parts.residuals(rest, displacement).iter().sum();
            }
            None => break,
        }
    }
    parts.parent = vec![None; parts.motions.len()];
    if parts.motions.len() > 1 {
        refine_parts(rest, displacement, &mut parts, options);
        parts.parent = hierarchy(adjacency, &parts);
        chain_blends(rest, displacement, &mut parts);
    }
    parts
}

/// Moves the vertices that a part's motion on top of its parent's explains better (the band where an ear
/// meets the head) to that blend: `d ≈ u_parent + s (u_part − u_parent)`, `s ∈ [0, 1]`, with weight 1.
fn chain_blends(rest: &[Vec3], displacement: &[Vec<Vec3>], parts: &mut Parts) {
    let residual = parts.residuals(rest, displacement);
    let children: Vec<(usize, usize)> =
        (0..parts.motions.len()).filter_map(|p| parts.parent[p].map(|q| (p, q))).collect();
    for i in 0..rest.len() {
        let mut best = residual[i];
        let label = parts.label[i];
        for &(p, q) in children.iter().filter(|(p, q)| label == *p || label == *q) {
            let (mut re, mut ee, mut rr) = (0.0, 0.0, 0.0);
            for (k, d) in displacement.iter().enumerate() {
                let parent = moved(&parts.motions[q][k], &rest[i]);
                let (r, e) = (d[i] - parent, moved(&parts.motions[p][k], &rest[i]) - parent);
                (re, ee, rr) = (re + r.dot(&e), ee + e.norm_squared(), rr + r.norm_squared());
            }
            let s = if ee > 0.0 { (re / ee).clamp(0.0, 1.0) } else { 0.0 };
            let left = (rr - 2.0 * s * re + s * s * ee).max(0.0);
            if left < best * (1.0 - 1e-9) - 1e-300 {
                best = left;
                (parts.label[i], parts.chain[i], parts.w[i]) = (p, Some(s), 1.0);
            }
        }
    }
}

/// Whether the newest part explains its own region well (relative RMS residual at most
/// [`NEW_PART_RESIDUAL`]): a patch of a non-rigid motion (a smile) is not a part.
fn newest_is_rigid(parts: &Parts, rest: &[Vec3], displacement: &[Vec<Vec3>]) -> bool {
    let p = parts.motions.len() - 1;
    let residual = parts.residuals(rest, displacement);
    let members = parts.members(p);
    let left: Real = members.iter().map(|&i| residual[i]).sum();
    let moved: Real =
        members.iter().map(|&i| displacement.iter().map(|d| d[i].norm_squared()).sum::<Real>()).sum();
    moved > 0.0 && left <= NEW_PART_RESIDUAL * NEW_PART_RESIDUAL * moved
}

/// Re-assigns and refits until the labels settle, dropping parts that move too few vertices.
fn settle(rest: &[Vec3], displacement: &[Vec<Vec3>], parts: &mut Parts) {
    for _ in 0..SETTLE_ROUNDS {
        parts.iterations += 1;
        let changed = assign(rest, displacement, parts);
        drop_small(parts);
        fit_parts(rest, displacement, parts, &vec![true; parts.motions.len()]);
        if !changed {
            break;
        }
    }
    assign(rest, displacement, parts);
}

/// Puts every vertex in the part that explains it best, with its best weight there; a vertex changes part
/// only for a strictly smaller residual. Returns whether any vertex changed part.
pub(crate) fn assign(rest: &[Vec3], displacement: &[Vec<Vec3>], parts: &mut Parts) -> bool {
    let mut changed = false;
    for i in 0..rest.len() {
        let d = || displacement.iter().map(|d| d[i]);
        let current = parts.label[i].min(parts.motions.len() - 1);
        let (mut best_w, mut best_r) = best_weight(rest[i], d(), &parts.motions[current]);
        let mut best_p = current;
        for (p, m) in parts.motions.iter().enumerate() {
            if p == current {
                continue;
            }
            let (w, r) = best_weight(rest[i], d(), m);
            if r < best_r * (1.0 - 1e-9) - 1e-300 {
                (best_w, best_r, best_p) = (w, r, p);
            }
        }
        changed |= best_p != parts.label[i];
        parts.label[i] = best_p;
        parts.w[i] = best_w;
        parts.chain[i] = None;
    }
    changed
}

/// Refits the motions of each part `p` with `which[p]` to its own vertices (Kabsch, weighted by `w²`).
pub(crate) fn fit_parts(rest: &[Vec3], displacement: &[Vec<Vec3>], parts: &mut Parts, which: &[bool]) {
    for p in (0..parts.motions.len()).filter(|&p| which[p]) {
        let members = parts.own_members(p);
        let (sub_rest, sub_displacement) = subset(rest, displacement, &members);
        let w: Vec<Real> = members.iter().map(|&i| parts.w[i]).collect();
        fit_motions(&sub_rest, &sub_displacement, &w, &mut parts.motions[p]);
    }
}

/// Drops the parts that move fewer than [`min_part_vertices`] vertices; their vertices go to the first part
/// until the next assignment.
fn drop_small(parts: &mut Parts) {
    let n = parts.label.len();
    let mut moving = vec![0usize; parts.motions.len()];
    for i in 0..n {
        if parts.w[i] > 0.5 {
            moving[parts.label[i]] += 1;
        }
    }
    let keep: Vec<bool> = moving.iter().map(|&m| m >= min_part_vertices(n)).collect();
    if keep.iter().all(|&k| k) || !keep.iter().any(|&k| k) {
        return;
    }
    let mut new_index = vec![0; keep.len()];
    let mut next = 0;
    for (p, &k) in keep.iter().enumerate() {
        new_index[p] = next;
        next += usize::from(k);
    }
    let first = keep.iter().position(|&k| k).unwrap_or(0);
    for l in parts.label.iter_mut() {
        *l = if keep[*l] { new_index[*l] } else { new_index[first] };
    }
    let motions = std::mem::take(&mut parts.motions);
    parts.motions = motions.into_iter().zip(&keep).filter(|(_, k)| **k).map(|(m, _)| m).collect();
}

/// The motions of a new part: Kabsch from the rest to each pose over the region around the vertex whose
/// neighbourhood has the largest residual (a breadth-first ring of vertices on the mesh).
fn seed_motions(
    rest: &[Vec3],
    displacement: &[Vec<Vec3>],
    adjacency: &Adjacency,
    residual: &[Real],
) -> Option<Vec<Motion>> {
    let n = rest.len();
    let local = |i: usize| residual[i] + adjacency.of(i).iter().map(|&j| residual[j as usize]).sum::<Real>();
    let centre = (0..n).max_by(|&a, &b| local(a).total_cmp(&local(b)))?;
    let size = min_part_vertices(n).max(8).min(n);
    let mut region = vec![centre];
    let mut seen = vec![false; n];
    seen[centre] = true;
    let mut next = 0;
    while next < region.len() && region.len() < size {
        for &j in adjacency.of(region[next]) {
            if !seen[j as usize] && region.len() < size {
                seen[j as usize] = true;
                region.push(j as usize);
            }
        }
        next += 1;
    }
    if region.len() < 3 {
        return None;
    }
    let x: Vec<Vec3> = region.iter().map(|&i| rest[i]).collect();
    let ones = vec![1.0; x.len()];
    displacement
        .iter()
        .map(|d| {
            let y: Vec<Vec3> = region.iter().map(|&i| rest[i] + d[i]).collect();
            fit_rigid(&x, &y, &ones)
        })
        .collect()
}

/// Solves each part exactly by eq. 2 on its own vertices: the joint refinement from the decomposition's
/// weights and motions.
fn refine_parts(rest: &[Vec3], displacement: &[Vec<Vec3>], parts: &mut Parts, options: &WeightsOptions) {
    for p in 0..parts.motions.len() {
        let members = parts.members(p);
        let (sub_rest, sub_displacement) = subset(rest, displacement, &members);
        if sub_displacement.iter().flatten().all(|d| d.norm_squared() == 0.0) {
            continue;
        }
        // Warm-started from the decomposition's weights and motions (settled by the alternation's steps).
        let start = Single {
            w: members.iter().map(|&i| parts.w[i]).collect(),
            motions: parts.motions[p].clone(),
            iterations: 0,
        };
        let single = refine_single(&sub_rest, &sub_displacement, start, options);
        for (&i, &w) in members.iter().zip(&single.w) {
            parts.w[i] = w;
        }
        parts.motions[p] = single.motions;
        parts.iterations += single.iterations;
    }
}

/// The rest positions and displacements of some vertices.
pub(crate) fn subset(
    rest: &[Vec3],
    displacement: &[Vec<Vec3>],
    members: &[usize],
) -> (Vec<Vec3>, Vec<Vec<Vec3>>) {
    let sub_rest = members.iter().map(|&i| rest[i]).collect();
    let sub_displacement = displacement.iter().map(|d| members.iter().map(|&i| d[i]).collect()).collect();
    (sub_rest, sub_displacement)
}

/// Each part's parent: the part (or the still body, `None`) it shares the longest border with over the mesh
/// edges, a vertex counting as still below `w = 0.1`; a cycle of parents is cut at the part with the longest
/// border to the still body.
pub(crate) fn hierarchy(adjacency: &Adjacency, parts: &Parts) -> Vec<Option<usize>> {
    let count = parts.motions.len();
    // Node `count` is the still body.
    let node = |i: usize| if parts.w[i] >= 0.1 { parts.label[i] } else { count };
    let mut touches = vec![vec![0usize; count + 1]; count + 1];
    for i in 0..parts.label.len() {
        for &j in adjacency.of(i) {
            let (a, b) = (node(i), node(j as usize));
            if a != b {
                touches[a][b] += 1;
            }
        }
    }
    let mut parent: Vec<Option<usize>> = (0..count)
        .map(|p| {
            let best = (0..=count).filter(|&q| q != p).max_by_key(|&q| (touches[p][q], q == count))?;
            (best != count && touches[p][best] > 0).then_some(best)
        })
        .collect();
    for start in 0..count {
        // Follow the parents; a walk longer than the part count is in a cycle.
        let mut path = vec![start];
        while let Some(q) = parent[*path.last().unwrap_or(&start)] {
            if path.contains(&q) {
                let cycle = &path[path.iter().position(|&x| x == q).unwrap_or(0)..];
                let root = cycle.iter().copied().max_by_key(|&x| touches[x][count]).unwrap_or(q);
                parent[root] = None;
                break;
            }
            path.push(q);
        }
    }
    parent
}
