//! The weight field regularised on the mesh: a Laplacian term over the mesh's edges.
//!
//! With the motions fixed, the weights minimise `Σ_i (a_i w_i² − 2 b_i w_i) + μ Σ_(i,j) (w_i − w_j)²` over
//! `w ∈ [0, 1]ⁿ`, where `a_i = Σ_k |u_ik|²` and `b_i = Σ_k d_ik · u_ik` are eq. 2's data term for vertex `i`
//! under its part's motions `u_ik = T_k(v_i) − v_i`. Where a vertex's own data says little (near a rotation
//! axis, `u ≈ 0`) its neighbours decide; where noise makes a still vertex look as if it moved, its still
//! neighbours pull it back. The bounds are kept by an active set: the free weights are solved by conjugate
//! gradients (Jacobi-preconditioned), weights beyond a bound are held there, and held weights whose gradient
//! points inside are freed again.

use crate::math::Real;

/// The undirected edges of a triangle mesh, each once, and each vertex's neighbours (CSR).
pub(crate) struct Adjacency {
    /// `start[i]..start[i + 1]` indexes `neighbours` for vertex `i`.
    pub start: Vec<usize>,
    /// The neighbours of every vertex, one after the other.
    pub neighbours: Vec<u32>,
}

impl Adjacency {
    /// The adjacency of the mesh's triangles over `vertex_count` vertices.
    pub fn new(vertex_count: usize, triangles: &[[u32; 3]]) -> Adjacency {
        let mut edges: Vec<(u32, u32)> = Vec::with_capacity(6 * triangles.len());
        for t in triangles {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                if a != b {
                    edges.push((a, b));
                    edges.push((b, a));
                }
            }
        }
        edges.sort_unstable();
        edges.dedup();
        let mut start = vec![0; vertex_count + 1];
        for &(a, _) in &edges {
            start[a as usize + 1] += 1;
        }
        for i in 0..vertex_count {
            start[i + 1] += start[i];
        }
        Adjacency { start, neighbours: edges.into_iter().map(|(_, b)| b).collect() }
    }

    /// The neighbours of vertex `i`.
    pub fn of(&self, i: usize) -> &[u32] {
        &self.neighbours[self.start[i]..self.start[i + 1]]
    }
}

/// The data term of one vertex: `a = Σ_k |u_k|²`, `b = Σ_k d_k · u_k`.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct DataTerm {
    pub a: Real,
    pub b: Real,
}

/// Active-set rounds of the bounded solve.
const ACTIVE_SET_ROUNDS: usize = 8;
/// Conjugate-gradient iterations per round, at most.
const CG_ITERATIONS: usize = 400;

/// Minimises the regularised energy over `w ∈ [lower, upper]` for the vertices that are not `fixed`; fixed ones
/// keep their weight and act as boundary values. `w` is the start and the result.
pub(crate) fn smooth_weights(
    adjacency: &Adjacency,
    data: &[DataTerm],
    (mu, [lower, upper]): (Real, [Real; 2]),
    fixed: &[bool],
    w: &mut [Real],
) {
    let n = w.len();
    // A vertex without data or neighbours would be singular: a tiny pull to 0 keeps it defined.
    let mean_a = data.iter().map(|d| d.a).sum::<Real>() / n.max(1) as Real;
    let epsilon = 1e-12 * mean_a.max(Real::MIN_POSITIVE);
    let mut held: Vec<bool> = fixed.to_vec();
    for _ in 0..ACTIVE_SET_ROUNDS {
        solve_free(adjacency, data, mu, epsilon, &held, w);
        let mut changed = false;
        for i in 0..n {
            if fixed[i] {
                continue;
            }
            let hold = if w[i] < lower {
                w[i] = lower;
                true
            } else if w[i] > upper {
                w[i] = upper;
                true
            } else if held[i] {
                // Held at a bound: stay while the energy's gradient points outward.
                let lap: Real = adjacency.of(i).iter().map(|&j| w[i] - w[j as usize]).sum();
                let g = data[i].a * w[i] - data[i].b + mu * lap;
                (w[i] <= lower && g > 0.0) || (w[i] >= upper && g < 0.0)
            } else {
                false
            };
            changed |= hold != held[i];
            held[i] = hold;
        }
        if !changed {
            break;
        }
    }
}

/// Conjugate gradients on `(diag(a) + μ L) w = b` over the vertices not `held`, the held ones as boundary
/// values.
fn solve_free(
    adjacency: &Adjacency,
    data: &[DataTerm],
    mu: Real,
    epsilon: Real,
    held: &[bool],
    w: &mut [Real],
) {
    let n = w.len();
    let degree = |i: usize| adjacency.of(i).len() as Real;
    let apply = |x: &[Real], out: &mut [Real]| {
        for i in 0..n {
            out[i] = if held[i] {
                0.0
            } else {
                let off: Real =
                    adjacency.of(i).iter().filter(|&&j| !held[j as usize]).map(|&j| x[j as usize]).sum();
                (data[i].a + epsilon + mu * degree(i)) * x[i] - mu * off
            };
        }
    };
    // The right-hand side with the held neighbours moved over.
    let rhs: Vec<Real> = (0..n)
        .map(|i| {
            if held[i] {
                return 0.0;
            }
            let boundary: Real =
                adjacency.of(i).iter().filter(|&&j| held[j as usize]).map(|&j| w[j as usize]).sum();
            data[i].b + mu * boundary
        })
        .collect();
    let diag: Vec<Real> = (0..n).map(|i| data[i].a + epsilon + mu * degree(i)).collect();
    let mut ax = vec![0.0; n];
    apply(w, &mut ax);
    let mut r: Vec<Real> = (0..n).map(|i| if held[i] { 0.0 } else { rhs[i] - ax[i] }).collect();
    let norm_b = rhs.iter().map(|x| x * x).sum::<Real>().sqrt();
    if norm_b <= 0.0 {
        return;
    }
    let mut z: Vec<Real> = (0..n).map(|i| r[i] / diag[i]).collect();
    let mut p = z.clone();
    let mut rz: Real = r.iter().zip(&z).map(|(a, b)| a * b).sum();
    let mut ap = vec![0.0; n];
    for _ in 0..CG_ITERATIONS {
        if r.iter().map(|x| x * x).sum::<Real>().sqrt() <= 1e-10 * norm_b {
            break;
        }
        apply(&p, &mut ap);
        let pap: Real = p.iter().zip(&ap).map(|(a, b)| a * b).sum();
        if pap <= 0.0 {
            break;
        }
        let alpha = rz / pap;
        for i in 0..n {
            if !held[i] {
                w[i] += alpha * p[i];
                r[i] -= alpha * ap[i];
            }
        }
        for i in 0..n {
            z[i] = if held[i] { 0.0 } else { r[i] / diag[i] };
        }
        let rz_new: Real = r.iter().zip(&z).map(|(a, b)| a * b).sum();
        let beta = rz_new / rz;
        rz = rz_new;
        for i in 0..n {
            p[i] = z[i] + beta * p[i];
        }
    }
}
