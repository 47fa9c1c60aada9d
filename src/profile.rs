//! Printer, surface and paper profiles: what a machine (or a painting) can make, as typed, validated values.
//!
//! Profiles are data (`profiles/*.toml`, read by [`crate::io::profile`]); there is no default profile, so a
//! caller always chooses one. All lengths are millimetres.

/// How a printer builds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Technology {
    /// Fused filament (a nozzle draws each layer).
    Fdm,
    /// Masked stereolithography (an LCD exposes each layer of resin).
    Resin,
    /// A full-colour process (binder or material jetting, multi-jet fusion) that prints the albedo.
    Colour,
}

impl Technology {
    /// The usual name: `FDM`, `resin`, `full-colour`.
    pub fn label(self) -> &'static str {
        match self {
            Technology::Fdm => "FDM",
            Technology::Resin => "resin",
            Technology::Colour => "full-colour",
        }
    }
}

/// Allowed and default layer heights, in mm.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct LayerRange {
    /// Thinnest layer.
    pub min: f64,
    /// The usual layer.
    pub default: f64,
    /// Thickest layer.
    pub max: f64,
}

/// A 3-D printer.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PrinterProfile {
    /// Short identifier (`prusa-mk4`), used on the command line.
    pub id: String,
    /// Display name.
    pub name: String,
    /// Maker.
    pub maker: String,
    /// Where the values come from.
    pub source: String,
    /// How it builds.
    pub technology: Technology,
    /// Build volume x, y, z in mm.
    pub build_volume_mm: [f64; 3],
    /// Nozzle diameter (FDM) in mm.
    pub nozzle_mm: Option<f64>,
    /// Smallest feature in the plane, mm: the nozzle for FDM, the pixel for resin.
    pub xy_resolution_mm: f64,
    /// Layer heights.
    pub layer_height_mm: LayerRange,
    /// Thinnest wall it builds reliably, mm.
    pub min_wall_mm: f64,
    /// Default backing-plate thickness, mm.
    pub plate_thickness_mm: f64,
    /// True when it prints colour (the albedo).
    pub colour: bool,
    /// Deepest relief it can carry, mm (a surface such as a canvas); `None`: only the build volume limits it.
    pub max_depth_mm: Option<f64>,
}

/// A surface that carries a relief, such as a painting's canvas.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SurfaceProfile {
    /// Short identifier (`canvas-oil`).
    pub id: String,
    /// Display name.
    pub name: String,
    /// Maker, or `generic`.
    pub maker: String,
    /// Where the values come from.
    pub source: String,
    /// The material (`canvas`, `panel`, …).
    pub material: String,
    /// Width and height of the surface, mm.
    pub size_mm: [f64; 2],
    /// Relief depth as a fraction of the object's height.
    pub depth_ratio: f64,
    /// Deepest relief the surface can carry, mm.
    pub max_depth_mm: f64,
    /// Smallest feature that can be modelled, mm.
    pub min_feature_mm: f64,
}

/// A sheet of paper or card for a 2-D printer: papercraft nets and flat-print posters.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PaperProfile {
    /// Short identifier (`a4`).
    pub id: String,
    /// Display name.
    pub name: String,
    /// The standard or maker.
    pub maker: String,
    /// Where the values come from.
    pub source: String,
    /// Width and height of the sheet (portrait), mm.
    pub size_mm: [f64; 2],
    /// Unprintable margins: top, right, bottom, left, mm.
    pub margins_mm: [f64; 4],
    /// Paper weight, g/m².
    pub grammage_gsm: f64,
    /// Print resolution of raster images, dots per inch.
    pub dpi: f64,
}

impl PaperProfile {
    /// The printable area as `[x0, y0, x1, y1]` in sheet millimetres (y down from the top edge).
    pub fn printable_mm(&self) -> [f64; 4] {
        let [top, right, bottom, left] = self.margins_mm;
        [left, top, self.size_mm[0] - right, self.size_mm[1] - bottom]
    }

    /// Width and height of the printable area, mm.
    pub fn printable_size_mm(&self) -> [f64; 2] {
        let [x0, y0, x1, y1] = self.printable_mm();
        [x1 - x0, y1 - y0]
    }
}

/// Any profile.
#[derive(Clone, Debug, PartialEq)]
pub enum Profile {
    /// A 3-D printer.
    Printer(PrinterProfile),
    /// A surface such as a canvas.
    Surface(SurfaceProfile),
    /// A sheet of paper.
    Paper(PaperProfile),
}

impl Profile {
    /// The identifier.
    pub fn id(&self) -> &str {
        match self {
            Profile::Printer(p) => &p.id,
            Profile::Surface(s) => &s.id,
            Profile::Paper(p) => &p.id,
        }
    }

    /// The display name.
    pub fn name(&self) -> &str {
        match self {
            Profile::Printer(p) => &p.name,
            Profile::Surface(s) => &s.name,
            Profile::Paper(p) => &p.name,
        }
    }

    /// `printer` or `surface`.
    pub fn kind(&self) -> &'static str {
        match self {
            Profile::Printer(_) => "printer",
            Profile::Surface(_) => "surface",
            Profile::Paper(_) => "paper",
        }
    }

    /// A one-line description of what it can make.
    pub fn summary(&self) -> String {
        match self {
            Profile::Printer(p) => format!(
                "{} printer, {} × {} × {} mm, layers {}–{} mm",
                p.technology.label(),
                p.build_volume_mm[0],
                p.build_volume_mm[1],
                p.build_volume_mm[2],
                p.layer_height_mm.min,
                p.layer_height_mm.max
            ),
            Profile::Surface(s) => format!(
                "{} surface, {} × {} mm, relief depth {:.1} % of the height (at most {} mm)",
                s.material,
                s.size_mm[0],
                s.size_mm[1],
                100.0 * s.depth_ratio,
                s.max_depth_mm
            ),
            Profile::Paper(p) => {
                let [w, h] = p.printable_size_mm();
                format!(
                    "paper, {} × {} mm (printable {w:.0} × {h:.0} mm), {} g/m², {} dpi",
                    p.size_mm[0], p.size_mm[1], p.grammage_gsm, p.dpi
                )
            }
        }
    }
}
