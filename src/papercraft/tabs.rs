//! Glue tabs: trapezoids on cut edges, as tall as the free angle at both ends and the piece's other faces
//! and tabs allow.

use crate::papercraft::context::EPS_OVERLAP;
use crate::papercraft::geom::*;

/// Free angle at `a`, measured from the direction `a -> b` towards the tab
/// side (`sign` = +1 at the start vertex, -1 at the end vertex), before the
/// first face or tab of the piece that has a corner at `a`.
#[allow(clippy::too_many_arguments)]
fn free_angle(
    a: P2,
    b: P2,
    sign: f64,
    own: usize,
    faces: &[[P2; 3]],
    grid: &Grid,
    tabs: &[Vec<P2>],
    tab_grid: &Grid,
) -> f64 {
    let u = sub(b, a);
    let tol = 1e-7 * (1.0 + norm(u));
    let bb = [a[0] - tol, a[1] - tol, a[0] + tol, a[1] + tol];
    let mut best = std::f64::consts::PI;
    let mut consider = |d: P2| {
        let r = (sign * cross(u, d)).atan2(dot(u, d));
        let r = if r < -1e-12 { r + 2.0 * std::f64::consts::PI } else { r.max(0.0) };
        if r < best {
            best = r;
        }
    };
    let mut visit = |poly: &[P2]| {
        let n = poly.len();
        for c in 0..n {
            if dist(poly[c], a) <= tol {
                consider(sub(poly[(c + 1) % n], a));
                consider(sub(poly[(c + n - 1) % n], a));
            }
        }
    };
    grid.any(&bb, |id| {
        if id as usize != own {
            visit(&faces[id as usize]);
        }
        false
    });
    tab_grid.any(&bb, |id| {
        visit(&tabs[id as usize]);
        false
    });
    best
}

/// A trapezoid on the base `a`, `b` (outward on the right of `a → b` in y-down page space), with base angles
/// `ta`, `tb` and height `h`.
pub(super) fn tab_polygon(a: P2, b: P2, ta: f64, tb: f64, h: f64) -> Vec<P2> {
    let l = dist(a, b);
    let e = mul(sub(b, a), 1.0 / l);
    let out = [-e[1], e[0]];
    let (ca, cb) = (1.0 / ta.tan(), 1.0 / tb.tan());
    vec![a, b, add(b, add(mul(out, h), mul(e, -h * cb))), add(a, add(mul(out, h), mul(e, h * ca)))]
}

/// A tab under this height (mm) is too small to hold glue by hand; it is kept (better than none) and counted.
pub(super) const MIN_TAB_MM: f64 = 2.0;
/// A tab on a base shorter than this (mm) is counted as too small.
pub(super) const MIN_TAB_BASE_MM: f64 = 3.0;
/// The steepest base angle of a tab (degrees); it is also kept under 85 % of the mate face's angle, so the
/// tab stays under that face once glued.
const MAX_TAB_ANGLE_DEG: f64 = 60.0;
/// Tabs lower than this (mm) are not drawn: the edge gets a mark.
const TAB_FLOOR_MM: f64 = 0.25;

/// How the tabs went.
#[derive(Default)]
pub(super) struct TabStats {
    pub tabs: usize,
    pub shrunk: usize,
    pub moved: usize,
    pub marks: usize,
    /// Tabs under [`MIN_TAB_MM`] tall or on a base under [`MIN_TAB_BASE_MM`].
    pub below_min: usize,
}

/// One side of a cut edge as a tab base: its piece, face, segment and the base angles the piece allows.
pub(super) struct TabSide {
    pub piece: usize,
    pub face: usize,
    pub a: P2,
    pub b: P2,
    pub ta: f64,
    pub tb: f64,
}

impl TabSide {
    /// The tallest tab the base angles allow, capped at `tab_mm`.
    fn h0(&self, tab_mm: f64) -> f64 {
        let hmax = 0.9 * dist(self.a, self.b) / (1.0 / self.ta.tan() + 1.0 / self.tb.tan());
        tab_mm.min(hmax)
    }
}

/// Places tabs piece by piece (local frames): each tab clear of its piece's faces and earlier tabs.
pub(super) struct TabPlacer<'a> {
    faces: &'a [Vec<[P2; 3]>],
    grids: Vec<Grid>,
    tab_grids: Vec<Grid>,
    pub tabs: Vec<Vec<Vec<P2>>>,
    pub stats: TabStats,
}

impl<'a> TabPlacer<'a> {
    /// `faces[p]`: the faces of piece `p` in its frame; `cell`: the grid cell size.
    pub fn new(faces: &'a [Vec<[P2; 3]>], cell: f64) -> TabPlacer<'a> {
        let grids = faces
            .iter()
            .map(|fs| {
                let mut g = Grid::new(cell);
                for (j, t) in fs.iter().enumerate() {
                    g.insert(j as u32, &bbox(t));
                }
                g
            })
            .collect();
        TabPlacer {
            faces,
            grids,
            tab_grids: faces.iter().map(|_| Grid::new(cell)).collect(),
            tabs: faces.iter().map(|_| Vec::new()).collect(),
            stats: TabStats::default(),
        }
    }

    /// The side's base angles: at most [`MAX_TAB_ANGLE_DEG`], 85 % of the mate face's angles `mate` at
    /// `a` and `b`, and 80 % of the free angle the piece leaves at each end.
    pub fn side(&self, piece: usize, face: usize, a: P2, b: P2, mate: [f64; 2]) -> TabSide {
        let p = piece;
        let fa =
            free_angle(a, b, 1.0, face, &self.faces[p], &self.grids[p], &self.tabs[p], &self.tab_grids[p]);
        let fb =
            free_angle(b, a, -1.0, face, &self.faces[p], &self.grids[p], &self.tabs[p], &self.tab_grids[p]);
        let max = MAX_TAB_ANGLE_DEG.to_radians();
        let ta = (0.85 * mate[0]).min(max).min(0.8 * fa);
        let tb = (0.85 * mate[1]).min(max).min(0.8 * fb);
        TabSide { piece, face, a, b, ta, tb }
    }

    /// The tallest tab on `side` (from the nominal height down in steps of 15 %) clear of the piece's faces
    /// and tabs.
    fn fit(&self, side: &TabSide, tab_mm: f64) -> Option<(Vec<P2>, f64)> {
        let p = side.piece;
        let mut h = side.h0(tab_mm);
        while h >= TAB_FLOOR_MM {
            let poly = tab_polygon(side.a, side.b, side.ta, side.tb, h);
            let bb = bbox(&poly);
            let hit = self.grids[p]
                .any(&bb, |id| convex_overlap(&poly, &self.faces[p][id as usize], EPS_OVERLAP))
                || self.tab_grids[p]
                    .any(&bb, |id| convex_overlap(&poly, &self.tabs[p][id as usize], EPS_OVERLAP));
            if !hit {
                return Some((poly, h));
            }
            h *= 0.85;
        }
        None
    }

    /// The tab of a cut edge on the side where the taller one fits (the side with room for the nominal
    /// height first); `None` when none fits on either side (the edge gets a mark).
    pub fn place(&mut self, sides: &[TabSide; 2], tab_mm: f64) -> Option<(usize, Vec<P2>, f64)> {
        let pref = if sides[1].h0(tab_mm) > sides[0].h0(tab_mm) + 1e-9 { 1 } else { 0 };
        let fits = [self.fit(&sides[pref], tab_mm), self.fit(&sides[1 - pref], tab_mm)];
        let pick = match (&fits[0], &fits[1]) {
            (Some(x), Some(y)) if y.1 > x.1 + 1e-9 && x.1 < MIN_TAB_MM => 1,
            (None, Some(_)) => 1,
            (None, None) => {
                self.stats.marks += 1;
                return None;
            }
            _ => 0,
        };
        let s = if pick == 0 { pref } else { 1 - pref };
        let (poly, h) = fits[pick].clone().expect("a fitting tab");
        let p = sides[s].piece;
        self.tab_grids[p].insert(self.tabs[p].len() as u32, &bbox(&poly));
        self.tabs[p].push(poly.clone());
        self.stats.tabs += 1;
        self.stats.shrunk += usize::from(h < tab_mm - 1e-9);
        self.stats.moved += usize::from(s != pref);
        self.stats.below_min +=
            usize::from(h < MIN_TAB_MM.min(tab_mm) - 1e-9 || dist(sides[s].a, sides[s].b) < MIN_TAB_BASE_MM);
        Some((s, poly, h))
    }
}
