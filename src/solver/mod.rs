//! TEMPORARY plain CG stand-in with the final API, replaced by the multigrid solver.
#![allow(missing_docs)]

#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct PoissonOptions {
    pub tolerance: f64,
    pub max_iterations: usize,
}
impl Default for PoissonOptions {
    fn default() -> Self {
        PoissonOptions { tolerance: 1e-8, max_iterations: 20000 }
    }
}
#[derive(Clone, Debug, serde::Serialize)]
pub struct PoissonReport {
    pub iterations: usize,
    pub relative_residual: f64,
    pub unknown_count: usize,
    pub level_count: usize,
    pub converged: bool,
}
#[derive(Debug, thiserror::Error)]
pub enum SolverError {
    #[error("not converged after {iterations} iterations (relative residual {relative_residual:e})")]
    NotConverged { iterations: usize, relative_residual: f64 },
}
#[derive(Default)]
pub struct PoissonSolver;
impl PoissonSolver {
    pub fn new() -> Self {
        PoissonSolver
    }
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &mut self,
        width: usize,
        height: usize,
        mask: &[bool],
        screen: Option<&[f64]>,
        b: &[f64],
        x: &mut [f64],
        options: &PoissonOptions,
    ) -> Result<PoissonReport, SolverError> {
        let n = width * height;
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let mut ax = vec![0.0; n];
        for k in 0..n {
            if !mask[k] {
                x[k] = 0.0;
            }
        }
        apply_operator(width, height, mask, screen, x, &mut ax);
        let mut r: Vec<f64> = (0..n).map(|k| if mask[k] { b[k] - ax[k] } else { 0.0 }).collect();
        let bn = dot(b, b).sqrt();
        let unknown_count = mask.iter().filter(|m| **m).count();
        if bn == 0.0 {
            x.iter_mut().for_each(|v| *v = 0.0);
            return Ok(PoissonReport {
                iterations: 0,
                relative_residual: 0.0,
                unknown_count,
                level_count: 1,
                converged: true,
            });
        }
        let mut p = r.clone();
        let mut rr = dot(&r, &r);
        let mut it = 0;
        while rr.sqrt() / bn > options.tolerance && it < options.max_iterations {
            apply_operator(width, height, mask, screen, &p, &mut ax);
            let alpha = rr / dot(&p, &ax);
            for k in 0..n {
                x[k] += alpha * p[k];
                r[k] -= alpha * ax[k];
            }
            let rr2 = dot(&r, &r);
            for k in 0..n {
                p[k] = r[k] + rr2 / rr * p[k];
            }
            rr = rr2;
            it += 1;
        }
        let rel = rr.sqrt() / bn;
        if rel > options.tolerance {
            return Err(SolverError::NotConverged { iterations: it, relative_residual: rel });
        }
        Ok(PoissonReport {
            iterations: it,
            relative_residual: rel,
            unknown_count,
            level_count: 1,
            converged: true,
        })
    }
}
pub fn apply_operator(
    width: usize,
    height: usize,
    mask: &[bool],
    screen: Option<&[f64]>,
    x: &[f64],
    y: &mut [f64],
) {
    for i in 0..height {
        for j in 0..width {
            let k = i * width + j;
            if !mask[k] {
                y[k] = 0.0;
                continue;
            }
            let mut v = 4.0 * x[k] + screen.map_or(0.0, |s| s[k] * x[k]);
            if j > 0 && mask[k - 1] {
                v -= x[k - 1];
            }
            if j + 1 < width && mask[k + 1] {
                v -= x[k + 1];
            }
            if i > 0 && mask[k - width] {
                v -= x[k - width];
            }
            if i + 1 < height && mask[k + width] {
                v -= x[k + width];
            }
            y[k] = v;
        }
    }
}
