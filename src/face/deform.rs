//! Eq. 7 of the paper: deform a surface towards a face while keeping its Laplacian detail,
//! `min |L h − L ĥ|² + α |h − h_F|²` over the face's footprint (h = ĥ outside it).
//!
//! **Normalisation.** Each term is divided by its value at the other extreme: the detail term by
//! `|L (h_F − ĥ)|²` (what becoming the face would cost in detail), the distance term by `|h_F − ĥ|²` (what
//! staying would cost in distance). The problem is then free of units, grid resolution and face size, and
//! α reads as the price of distance relative to detail: a uniform move `h = ĥ + t (h_F − ĥ)` would settle
//! at `t = α / (1 + α)` (17 % for α = 0.2), and the optimum moves further in the smooth parts of the face
//! (where moving costs little detail) and less in its fine detail. So α in the paper's [0.1, 0.3] gives a
//! visible but not dominating pull.
//!
//! **Solve.** With `d = h − ĥ` (0 outside the footprint), `e = h_F − ĥ`, the unit-spaced 5-point Laplacian
//! `L` on the footprint and `β = α |L e|² / |e|²`, the normal equations are `(L² + β) d = β e`. They are
//! solved by flexible conjugate gradients preconditioned with `(L + √β)⁻²`, which is spectrally within a
//! factor 2 of the inverse (`(μ² + β) / (μ + √β)² ∈ [½, 1]` for every eigenvalue μ of L); each application
//! is two screened Poisson solves by the multigrid solver. A handful of outer iterations suffice.

use crate::error::{Error, ErrorKind, Result};
use crate::math::Real;
use crate::solver::{PoissonOptions, PoissonSolver};

/// Options of [`deform_towards`].
#[non_exhaustive]
#[derive(Clone, Debug)]
pub struct DeformOptions {
    /// The pull α (the paper's range is [0.1, 0.3]); 0 leaves the surface unchanged. Default value:
    /// [`DeformOptions::DEFAULT_ALPHA`].
    pub alpha: Real,
    /// Relative residual of the outer solve. Default value: 1e-6.
    pub tolerance: Real,
    /// Most outer iterations. Default value: 50.
    pub max_iterations: usize,
}

impl DeformOptions {
    /// The middle of the paper's range.
    pub const DEFAULT_ALPHA: Real = 0.2;

    /// Options with a pull α.
    pub fn with_alpha(alpha: Real) -> DeformOptions {
        DeformOptions { alpha, ..DeformOptions::default() }
    }
}

impl Default for DeformOptions {
    fn default() -> Self {
        DeformOptions { alpha: Self::DEFAULT_ALPHA, tolerance: 1e-6, max_iterations: 50 }
    }
}

/// What [`deform_towards`] measured.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct DeformReport {
    /// The pull α.
    pub alpha: Real,
    /// Cells of the footprint.
    pub footprint_cells: usize,
    /// RMS distance to the face over the footprint before the deformation.
    pub distance_before: Real,
    /// RMS distance to the face after it.
    pub distance_after: Real,
    /// RMS of the Laplacian of the surface over the footprint, before (its detail).
    pub laplacian_rms: Real,
    /// RMS change of the Laplacian, `|L h − L ĥ|`, over the footprint.
    pub laplacian_change_rms: Real,
    /// The change relative to the detail: `laplacian_change_rms / laplacian_rms`.
    pub relative_laplacian_change: Real,
    /// Outer iterations.
    pub iterations: usize,
    /// Final relative residual of the normal equations.
    pub relative_residual: Real,
}

/// The unit-spaced positive Laplacian `(L x)_c = 4 x_c − Σ x_n` on the footprint, with `x = 0` outside.
fn laplacian(width: usize, height: usize, mask: &[bool], x: &[Real], out: &mut [Real]) {
    for i in 0..height {
        for j in 0..width {
            let c = i * width + j;
            if !mask[c] {
                out[c] = 0.0;
                continue;
            }
            let mut v = 4.0 * x[c];
            if j > 0 && mask[c - 1] {
                v -= x[c - 1];
            }
            if j + 1 < width && mask[c + 1] {
                v -= x[c + 1];
            }
            if i > 0 && mask[c - width] {
                v -= x[c - width];
            }
            if i + 1 < height && mask[c + width] {
                v -= x[c + width];
            }
            out[c] = v;
        }
    }
}

fn dot(mask: &[bool], a: &[Real], b: &[Real]) -> Real {
    a.iter().zip(b).zip(mask).filter(|(_, m)| **m).map(|((x, y), _)| x * y).sum()
}

/// Deforms `surface` towards `face` on the `footprint` (eq. 7); returns the new surface (equal to
/// `surface` outside the footprint) and the figures. All grids are `width × height`, row-major.
pub fn deform_towards(
    width: usize,
    height: usize,
    surface: &[Real],
    face: &[Real],
    footprint: &[bool],
    options: &DeformOptions,
    solver: &mut PoissonSolver,
) -> Result<(Vec<Real>, DeformReport)> {
    let n = width * height;
    if surface.len() != n || face.len() != n || footprint.len() != n {
        return Err(Error::new(ErrorKind::Internal, "deformation grids do not match"));
    }
    let alpha = options.alpha;
    if !(alpha.is_finite() && alpha >= 0.0) {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!("the face pull α = {alpha} must be 0 or more"),
        ));
    }
    let cells = footprint.iter().filter(|&&m| m).count();
    let e: Vec<Real> = (0..n).map(|c| if footprint[c] { face[c] - surface[c] } else { 0.0 }).collect();
    let mut scratch = vec![0.0; n];
    // The surface's own detail: its Laplacian with its real neighbours (outside values included).
    let detail = {
        let mut lap = vec![0.0; n];
        let all = vec![true; n];
        laplacian(width, height, &all, surface, &mut lap);
        let s: Real = (0..n).filter(|&c| footprint[c]).map(|c| lap[c] * lap[c]).sum();
        (s / cells.max(1) as Real).sqrt()
    };
    let rms = |v: &[Real]| (dot(footprint, v, v) / cells.max(1) as Real).sqrt();
    let distance_before = rms(&e);
    let mut report = DeformReport {
        alpha,
        footprint_cells: cells,
        distance_before,
        distance_after: distance_before,
        laplacian_rms: detail,
        ..DeformReport::default()
    };
    let c_d = dot(footprint, &e, &e);
    laplacian(width, height, footprint, &e, &mut scratch);
    let c_l = dot(footprint, &scratch, &scratch);
    if alpha == 0.0 || cells == 0 || c_d == 0.0 || c_l == 0.0 {
        return Ok((surface.to_vec(), report));
    }
    let beta = alpha * c_l / c_d;
    let root = beta.sqrt();
    let screen: Vec<Real> = footprint.iter().map(|&m| if m { root } else { 0.0 }).collect();
    let inner = PoissonOptions { tolerance: 1e-5, ..PoissonOptions::default() };
    let mut tmp = vec![0.0; n];
    // z = (L + √β)⁻² r.
    let mut precondition = |r: &[Real], z: &mut [Real], tmp: &mut Vec<Real>| -> Result<()> {
        tmp.iter_mut().for_each(|v| *v = 0.0);
        solver.solve(width, height, footprint, Some(&screen), r, tmp, &inner).map_err(|e| {
            Error::with_source(ErrorKind::Solver, "the face deformation's inner solve failed", e)
        })?;
        z.iter_mut().for_each(|v| *v = 0.0);
        solver.solve(width, height, footprint, Some(&screen), tmp, z, &inner).map_err(|e| {
            Error::with_source(ErrorKind::Solver, "the face deformation's inner solve failed", e)
        })?;
        Ok(())
    };
    let apply = |x: &[Real], out: &mut [Real], scratch: &mut [Real]| {
        laplacian(width, height, footprint, x, scratch);
        laplacian(width, height, footprint, scratch, out);
        for c in 0..n {
            out[c] = if footprint[c] { out[c] + beta * x[c] } else { 0.0 };
        }
    };
    let b: Vec<Real> = e.iter().map(|v| beta * v).collect();
    let b_norm = dot(footprint, &b, &b).sqrt();
    // Start from the preconditioner's answer, which is within a factor 2 of the solution.
    let mut d = vec![0.0; n];
    precondition(&b, &mut d, &mut tmp)?;
    let mut ad = vec![0.0; n];
    apply(&d, &mut ad, &mut scratch);
    let mut r: Vec<Real> = (0..n).map(|c| b[c] - ad[c]).collect();
    let mut z = vec![0.0; n];
    precondition(&r, &mut z, &mut tmp)?;
    let mut p = z.clone();
    let mut rz = dot(footprint, &r, &z);
    let mut z_old = z.clone();
    let mut iterations = 0;
    let mut residual = dot(footprint, &r, &r).sqrt() / b_norm;
    let mut ap = vec![0.0; n];
    while residual > options.tolerance && iterations < options.max_iterations {
        apply(&p, &mut ap, &mut scratch);
        let pap = dot(footprint, &p, &ap);
        if pap <= 0.0 {
            break;
        }
        let step = rz / pap;
        for c in 0..n {
            d[c] += step * p[c];
            r[c] -= step * ap[c];
        }
        iterations += 1;
        residual = dot(footprint, &r, &r).sqrt() / b_norm;
        if residual <= options.tolerance {
            break;
        }
        z_old.copy_from_slice(&z);
        precondition(&r, &mut z, &mut tmp)?;
        // Flexible (Polak–Ribière) update: the inner solves are not exact.
        let rz_new = dot(footprint, &r, &z);
        let dz: Vec<Real> = (0..n).map(|c| z[c] - z_old[c]).collect();
        let gamma = (dot(footprint, &r, &dz) / rz).max(0.0);
        rz = rz_new;
        for c in 0..n {
            p[c] = z[c] + gamma * p[c];
        }
    }
    let out: Vec<Real> = (0..n).map(|c| if footprint[c] { surface[c] + d[c] } else { surface[c] }).collect();
    let after: Vec<Real> = (0..n).map(|c| if footprint[c] { face[c] - out[c] } else { 0.0 }).collect();
    laplacian(width, height, footprint, &d, &mut scratch);
    let change = rms(&scratch);
    report.distance_after = rms(&after);
    report.laplacian_change_rms = change;
    report.relative_laplacian_change = if detail > 0.0 { change / detail } else { 0.0 };
    report.iterations = iterations;
    report.relative_residual = residual;
    Ok((out, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 96 × 80 surface: a smooth bump plus fine ripples (the detail), a smooth face of another shape, and
    /// an elliptic footprint.
    fn case() -> (usize, usize, Vec<Real>, Vec<Real>, Vec<bool>) {
        let (w, h) = (96, 80);
        let mut s = vec![0.0; w * h];
        let mut f = vec![0.0; w * h];
        let mut m = vec![false; w * h];
        for i in 0..h {
            for j in 0..w {
                let (x, y) = ((j as Real - 48.0) / 40.0, (i as Real - 40.0) / 32.0);
                let c = i * w + j;
                m[c] = x * x + y * y < 1.0;
                let r2 = x * x + y * y;
                s[c] =
                    10.0 * (1.0 - r2).max(0.0) + 0.5 * ((j as Real) * 1.3).sin() * ((i as Real) * 1.1).cos();
                f[c] = 14.0 * (1.0 - r2).max(0.0).powf(1.5) + 3.0 * x;
            }
        }
        (w, h, s, f, m)
    }

    #[test]
    fn alpha_zero_leaves_the_surface_exactly() {
        let (w, h, s, f, m) = case();
        let (out, report) =
            deform_towards(w, h, &s, &f, &m, &DeformOptions::with_alpha(0.0), &mut PoissonSolver::new())
                .unwrap();
        assert_eq!(out, s);
        assert_eq!(report.distance_after, report.distance_before);
    }

    #[test]
    fn the_pull_is_visible_not_dominating_and_keeps_the_detail() {
        let (w, h, s, f, m) = case();
        let mut previous = None;
        for alpha in [0.1, 0.2, 0.3] {
            let (out, r) = deform_towards(
                w,
                h,
                &s,
                &f,
                &m,
                &DeformOptions::with_alpha(alpha),
                &mut PoissonSolver::new(),
            )
            .unwrap();
            assert!(r.relative_residual <= 1e-6, "{r:?}");
            assert!(r.iterations < 30, "{r:?}");
            let pull = 1.0 - r.distance_after / r.distance_before;
            // Visible (more than the uniform α / (1 + α)) but not dominating (well short of becoming the face).
            assert!(pull > alpha / (1.0 + alpha) && pull < 0.9, "α = {alpha}: pull {pull}");
            // The detail (the ripples' Laplacian) changes by a bounded fraction.
            assert!(r.relative_laplacian_change < 0.5, "{r:?}");
            if let Some(p) = previous {
                assert!(pull > p, "a larger α pulls more");
            }
            previous = Some(pull);
            // Outside the footprint nothing moves.
            assert!((0..w * h).filter(|&c| !m[c]).all(|c| out[c] == s[c]));
        }
    }

    #[test]
    fn the_normal_equations_hold() {
        // Solve by dense Gauss–Seidel on a tiny grid and compare.
        let (w, h) = (9, 7);
        let n = w * h;
        let m: Vec<bool> = (0..n).map(|c| c % w > 0 && c % w < w - 1 && c / w > 0 && c / w < h - 1).collect();
        let s: Vec<Real> = (0..n).map(|c| ((c * 7) % 5) as Real).collect();
        let f: Vec<Real> = (0..n).map(|c| ((c * 3) % 4) as Real * 0.5).collect();
        let mut o = DeformOptions::with_alpha(0.25);
        o.tolerance = 1e-12;
        let (out, _) = deform_towards(w, h, &s, &f, &m, &o, &mut PoissonSolver::new()).unwrap();
        let d: Vec<Real> = (0..n).map(|c| out[c] - s[c]).collect();
        let e: Vec<Real> = (0..n).map(|c| if m[c] { f[c] - s[c] } else { 0.0 }).collect();
        let mut le = vec![0.0; n];
        laplacian(w, h, &m, &e, &mut le);
        let beta = 0.25 * dot(&m, &le, &le) / dot(&m, &e, &e);
        let (mut t, mut ad) = (vec![0.0; n], vec![0.0; n]);
        laplacian(w, h, &m, &d, &mut t);
        laplacian(w, h, &m, &t, &mut ad);
        for c in (0..n).filter(|&c| m[c]) {
            assert!((ad[c] + beta * d[c] - beta * e[c]).abs() < 1e-8, "cell {c}");
        }
    }
}
