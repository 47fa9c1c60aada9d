//! The unfolding context: the mesh, its topology, per-vertex stars and angle defects, the printable area,
//! and the checks that the options and every single face allow a net at all.

use crate::papercraft::geom::*;
use crate::papercraft::net::{NetOptions, UnfoldError};
use crate::papercraft::topology::{self as mesh, Topo};

/// Tolerance of the overlap tests between faces and tabs, mm.
pub(super) const EPS_OVERLAP: f64 = 1e-7;

/// What every step of the unfolding reads: the mesh (mm), its topology, the options and the printable area.
pub(crate) struct Ctx<'a> {
    pub pos: &'a [[f64; 3]],
    pub tris: &'a [[u32; 3]],
    pub uv: Option<&'a [[f32; 2]]>,
    pub topo: Topo,
    pub opts: &'a NetOptions,
    /// Printable area.
    pub area_w: f64,
    pub area_h: f64,
    /// Allowance around faces for tabs and spacing in fit checks.
    pub grow: f64,
    pub cell: f64,
    /// Faces around each vertex.
    pub vstar: Vec<Vec<u32>>,
    /// Angle defect per vertex (2π − corner angles); infinite on the boundary.
    pub vdefect: Vec<f64>,
}

impl Ctx<'_> {
    pub fn vpos(&self, f: u32, k: usize) -> P3 {
        self.pos[self.tris[f as usize][k % 3] as usize]
    }
    pub fn corner_of(&self, f: u32, v: u32) -> usize {
        self.tris[f as usize].iter().position(|&x| x == v).unwrap()
    }
    pub fn canonical(&self, f: u32) -> [P2; 3] {
        let [a, b, c] = [self.vpos(f, 0), self.vpos(f, 1), self.vpos(f, 2)];
        let l01 = dist3(a, b);
        let p0 = [0.0, 0.0];
        let p1 = [l01, 0.0];
        [p0, p1, place_third(p0, p1, dist3(a, c), dist3(b, c), l01)]
    }
    /// Interior angle of face `f` at mesh vertex `v` (3-D).
    pub fn angle_at(&self, f: u32, v: u32) -> f64 {
        let k = self.corner_of(f, v);
        let p = self.vpos(f, k);
        let a = sub3(self.vpos(f, k + 1), p);
        let b = sub3(self.vpos(f, k + 2), p);
        norm3(cross3(a, b)).atan2(dot3(a, b))
    }
}

/// The largest scale at which a face's hull fits the printable area with its tab allowance.
fn fitting_scale(hull: &[P2], w2: f64, h2: f64) -> f64 {
    hull_rects(hull)
        .iter()
        .map(|&(_, a, b)| (w2 / a).min(h2 / b).max((w2 / b).min(h2 / a)))
        .fold(0.0, f64::max)
}

fn check_options(opts: &NetOptions) -> Result<(), UnfoldError> {
    let vals = [
        opts.page_mm[0],
        opts.page_mm[1],
        opts.margin_mm,
        opts.footer_mm,
        opts.tab_mm,
        opts.fold_threshold_deg,
        opts.label_mm,
        opts.spacing_mm,
    ];
    if vals.iter().any(|v| !v.is_finite() || *v < 0.0)
        || opts.slit_leaf_deg.is_some_and(|v| !v.is_finite() || v < 0.0)
    {
        return Err(UnfoldError::BadOptions("all sizes must be finite and non-negative".into()));
    }
    Ok(())
}

impl<'a> Ctx<'a> {
    /// Checks the options and the mesh and builds the context; every single face must fit the printable
    /// area (otherwise the error tells the largest scale that fits).
    pub fn new(
        positions: &'a [[f64; 3]],
        triangles: &'a [[u32; 3]],
        uv: Option<&'a [[f32; 2]]>,
        opts: &'a NetOptions,
    ) -> Result<Ctx<'a>, UnfoldError> {
        check_options(opts)?;
        let area_w = opts.page_mm[0] - 2.0 * opts.margin_mm;
        let area_h = opts.page_mm[1] - 2.0 * opts.margin_mm - opts.footer_mm;
        let grow = opts.tab_mm + 0.5 * opts.spacing_mm;
        if area_w - 2.0 * grow <= 0.0 || area_h - 2.0 * grow <= 0.0 {
            return Err(UnfoldError::BadOptions(
                "page minus margins leaves no room for a face with tabs".into(),
            ));
        }
        mesh::validate(positions, triangles)?;
        if let Some(u) = uv
            && u.len() != 3 * triangles.len()
        {
            return Err(UnfoldError::UvCountMismatch { expected: 3 * triangles.len(), got: u.len() });
        }
        let topo = mesh::build(positions, triangles)?;
        let avg_len = topo.edges.iter().map(|e| e.length).sum::<f64>() / topo.edges.len().max(1) as f64;
        let mut ctx = Ctx {
            pos: positions,
            tris: triangles,
            uv,
            topo,
            opts,
            area_w,
            area_h,
            grow,
            cell: (1.5 * avg_len).max(1e-6),
            vstar: Vec::new(),
            vdefect: Vec::new(),
        };
        ctx.vertex_stars();
        ctx.check_faces_fit()?;
        Ok(ctx)
    }

    /// Faces around each vertex and the angle defects (infinite on the boundary and at cut-only edges).
    fn vertex_stars(&mut self) {
        let nv = self.pos.len();
        let mut vstar = vec![Vec::new(); nv];
        let mut vdefect = vec![2.0 * std::f64::consts::PI; nv];
        for (f, t) in self.tris.iter().enumerate() {
            for &v in t {
                vstar[v as usize].push(f as u32);
                vdefect[v as usize] -= self.angle_at(f as u32, v);
            }
        }
        for e in &self.topo.edges {
            if e.occ.len() != 2 || !e.hinge_ok {
                vdefect[e.v[0] as usize] = f64::INFINITY;
                vdefect[e.v[1] as usize] = f64::INFINITY;
            }
        }
        self.vstar = vstar;
        self.vdefect = vdefect;
    }

    fn check_faces_fit(&self) -> Result<(), UnfoldError> {
        let (w2, h2) = (self.area_w - 2.0 * self.grow, self.area_h - 2.0 * self.grow);
        let mut worst: Option<(usize, f64)> = None;
        for f in 0..self.tris.len() {
            let hull = convex_hull(self.canonical(f as u32).to_vec());
            if !hull_fits(&hull, self.grow, self.area_w, self.area_h) {
                let s = fitting_scale(&hull, w2, h2);
                if worst.is_none_or(|w| s < w.1) {
                    worst = Some((f, s));
                }
            }
        }
        let Some((face, _)) = worst else { return Ok(()) };
        let max_scale = (0..self.tris.len())
            .map(|f| fitting_scale(&convex_hull(self.canonical(f as u32).to_vec()), w2, h2))
            .fold(f64::INFINITY, f64::min);
        Err(UnfoldError::FaceTooLarge { face, max_scale })
    }
}
