//! The memory budget: each command's peak memory estimated from its grid size before the big allocations, and
//! the check against the memory the process may use (read by `io::memory`, or given by `--max-memory`).
//!
//! The estimates are the whole process's peak resident memory: a fixed part (the program, its threads, a
//! mesh) and bytes per grid cell, measured on the stages as they are (see the README's memory section) and
//! rounded up a little, so that a run either fits or is refused with a clear message before it allocates.

use crate::error::{Error, ErrorKind, Result};

/// One limit on the memory of the process: the most it may hold at its peak, and where that comes from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MemoryLimit {
    /// Bytes.
    pub bytes: u64,
    /// Where the limit comes from, in words (`--max-memory`, the free memory, `ulimit -v`, the cgroup).
    pub source: String,
}

impl MemoryLimit {
    /// A limit of `bytes` from `source`.
    pub fn new(bytes: u64, source: impl Into<String>) -> MemoryLimit {
        MemoryLimit { bytes, source: source.into() }
    }
}

/// A command's estimated peak, with what it is for and how to lower it.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// Bytes at the peak.
    pub bytes: u64,
    /// What is estimated, e.g. `a relief of 4096 × 3993 cells`.
    pub what: String,
    /// How to need less, e.g. `lower --resolution (1024 needs about 140 MiB)`.
    pub advice: String,
}

/// The budget of a run, for its report.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct MemoryReport {
    /// The estimated peak, bytes.
    pub estimate_bytes: u64,
    /// The smallest limit that applied, bytes (`None`: none known).
    pub limit_bytes: Option<u64>,
    /// Where that limit comes from.
    pub limit_source: Option<String>,
}

/// Bytes of the process besides its grids: the program, its thread stacks and allocator arenas in use, a
/// small mesh and the files of a run.
pub const BASE_BYTES: u64 = 12 << 20;

/// Peak bytes per grid cell of the `relief` command (the Poisson solve: the solver's vectors and multigrid
/// hierarchy, the right-hand side, the solution, mask and weights).
pub const RELIEF_BYTES_PER_CELL: u64 = 84;
/// Extra bytes per cell of a relief with colour (the albedo, kept through every stage).
pub const ALBEDO_BYTES_PER_CELL: u64 = 12;
/// Extra bytes per cell of the face prior (Ŝ, the edited gradients, the pulled surface).
pub const PRIOR_BYTES_PER_CELL: u64 = 40;
/// Peak bytes per cell of the `print` command (the compression's solves on the cropped relief).
pub const PRINT_BYTES_PER_CELL: u64 = 92;
/// Peak bytes per vertex of a print's adaptive top (the Delaunay triangulation and its queue of faces, then
/// the solid, its checks and its STL), counted from [`crate::solid::estimate_top_vertices`]: a top of pure
/// noise has a vertex at nearly every cell, which the grid's bytes per cell do not cover.
pub const PRINT_BYTES_PER_TOP_VERTEX: u64 = 250;
/// Peak bytes per cell of the `preview` command of a relief (its render mesh, whose grid triangles are not
/// stored, and one frame's transformed vertices and bins).
pub const PREVIEW_BYTES_PER_CELL: u64 = 60;
/// Peak bytes per cell of the `preview` command of a relief rendered from its decimation (the loaded relief,
/// its heat maps, the triangulation's f32 copy of the heights; measured, less the program's 18 MiB and the
/// frame: 15.7 on the tetrahedron's relief at 1024², 30.4 and 33.4 on the bunny's at 2048² and 4096², 27.4
/// at 2048² without its residual map).
pub const PREVIEW_DECIMATED_BYTES_PER_CELL: u64 = 30;
/// Peak bytes per vertex of a preview's decimation (the Delaunay triangulation, its queue, the render mesh).
pub const PREVIEW_BYTES_PER_VERTEX: u64 = 250;
/// Extra bytes per cell of the preview of a relief with colour (the albedo, held until the mesh is built).
pub const PREVIEW_ALBEDO_BYTES_PER_CELL: u64 = 4;
/// Peak bytes per supersample of a frame (its picture and coverage, and the PNG and GIF encoders' copies of
/// one frame at a time; each band of samples is scanned into a small G-buffer of its own).
pub const PREVIEW_BYTES_PER_SAMPLE: u64 = 4;
/// Bytes per mesh vertex and triangle (positions, poses, normals, the rasterizer's and the solver's copies).
pub const MESH_BYTES_PER_ELEMENT: u64 = 160;

/// The estimate of a run whose peak holds `per_cell` bytes for each of `cells` and `extra` more.
pub fn grid_estimate(cells: usize, per_cell: u64, extra: u64) -> u64 {
    BASE_BYTES + per_cell * cells as u64 + extra
}

/// Peak of a relief (the `relief` command, and the relief stage of `demo` and `portrait`) of `cells` cells.
pub fn relief_bytes(cells: usize, albedo: bool, prior: bool) -> u64 {
    let per_cell = RELIEF_BYTES_PER_CELL
        + if albedo { ALBEDO_BYTES_PER_CELL } else { 0 }
        + if prior { PRIOR_BYTES_PER_CELL } else { 0 };
    grid_estimate(cells, per_cell, 0)
}

/// Peak bytes per cell of `print` on a height map (no compression: the decoded picture, the relief made of
/// it and the solid's padded grid of heights).
pub const HEIGHT_MAP_PRINT_BYTES_PER_CELL: u64 = 20;

/// Peak of `print` on a relief of `cells` cells whose top has about `top_vertices` vertices.
pub fn print_bytes(cells: usize, albedo: bool, top_vertices: usize) -> u64 {
    let per_cell = PRINT_BYTES_PER_CELL + if albedo { 2 * ALBEDO_BYTES_PER_CELL } else { 0 };
    grid_estimate(cells, per_cell, PRINT_BYTES_PER_TOP_VERTEX * top_vertices as u64)
}

/// Peak of `print` on a height map of `cells` pixels whose top has about `top_vertices` vertices.
pub fn height_map_print_bytes(cells: usize, top_vertices: usize) -> u64 {
    grid_estimate(cells, HEIGHT_MAP_PRINT_BYTES_PER_CELL, PRINT_BYTES_PER_TOP_VERTEX * top_vertices as u64)
}

/// Peak of `preview` of a relief of `cells` cells, with frames of `samples` supersamples, rendered from a
/// decimation of about `decimated_vertices` vertices (`None`: from every cell).
pub fn preview_bytes(cells: usize, albedo: bool, samples: usize, decimated_vertices: Option<usize>) -> u64 {
    let colour = if albedo { PREVIEW_ALBEDO_BYTES_PER_CELL } else { 0 };
    let fixed = PREVIEW_BYTES_PER_SAMPLE * samples as u64;
    match decimated_vertices {
        None => grid_estimate(cells, PREVIEW_BYTES_PER_CELL + colour, fixed),
        Some(v) => grid_estimate(
            cells,
            PREVIEW_DECIMATED_BYTES_PER_CELL + colour,
            fixed + PREVIEW_BYTES_PER_VERTEX * v as u64,
        ),
    }
}

/// Peak bytes per cell of the `flat` command while it compresses the relief and meshes the inserts.
pub const FLAT_BYTES_PER_CELL: u64 = 160;
/// Bytes per cell of the `flat` command still held while it draws the poster.
pub const FLAT_POSTER_BYTES_PER_CELL: u64 = 85;
/// Bytes per pixel of the poster, and of a sheet of paper, while they are drawn and encoded (the pictures and
/// their PNGs).
pub const FLAT_BYTES_PER_POSTER_PIXEL: u64 = 7;
/// Bytes per pixel of the raised regions' decals (their pictures at the paper's resolution and PNGs).
pub const FLAT_BYTES_PER_DECAL_PIXEL: u64 = 10;
/// Bytes of the `flat` command besides its grid and poster while it draws (the encoders, the inserts).
pub const FLAT_POSTER_BASE_BYTES: u64 = 32 << 20;

/// Peak of `flat` of a relief of `cells` cells drawn on a poster of at most `poster_pixels` pixels, printed
/// on sheets of `sheet_pixels`, of which the fraction `raised` (of the object's cells) leaves the plane: the
/// larger of its two phases, the solves and the drawing of the poster, a sheet and the inserts' decals.
pub fn flat_bytes(cells: usize, poster_pixels: u64, sheet_pixels: u64, raised: f64) -> u64 {
    let solve = grid_estimate(cells, FLAT_BYTES_PER_CELL, 0);
    let draw = FLAT_POSTER_BASE_BYTES + FLAT_POSTER_BYTES_PER_CELL * cells as u64;
    let pictures = FLAT_BYTES_PER_POSTER_PIXEL * (poster_pixels + sheet_pixels);
    let decals = (FLAT_BYTES_PER_DECAL_PIXEL as f64 * raised.clamp(0.0, 1.0) * poster_pixels as f64) as u64;
    solve.max(draw + pictures + decals)
}

/// Peak bytes per cell of `papercraft` of a relief (the relief, and its surface meshed before simplification).
pub const PAPERCRAFT_BYTES_PER_CELL: u64 = 64;

/// Refuses an estimate above the smallest limit, with a message that says what needs how much, what is
/// available and from where, and how to need less; else returns the budget for the report.
pub fn check(estimate: &Estimate, limits: &[MemoryLimit]) -> Result<MemoryReport> {
    let smallest = limits.iter().min_by_key(|l| l.bytes);
    let report = MemoryReport {
        estimate_bytes: estimate.bytes,
        limit_bytes: smallest.map(|l| l.bytes),
        limit_source: smallest.map(|l| l.source.clone()),
    };
    match smallest {
        Some(limit) if estimate.bytes > limit.bytes => {
            let raise = if limit.source.contains("--max-memory") { ", or raise --max-memory" } else { "" };
            Err(Error::new(
                ErrorKind::InvalidOptions,
                format!(
                    "not enough memory for {}: it needs about {}, but {} is available ({}); {}{raise}",
                    estimate.what,
                    format_bytes(estimate.bytes),
                    format_bytes(limit.bytes),
                    limit.source,
                    estimate.advice
                ),
            ))
        }
        _ => Ok(report),
    }
}

/// Bytes in words: `512 KiB`, `140 MiB`, `1.5 GiB`.
pub fn format_bytes(bytes: u64) -> String {
    let b = bytes as f64;
    if b >= (1u64 << 30) as f64 {
        format!("{:.1} GiB", b / (1u64 << 30) as f64)
    } else if b >= (1u64 << 20) as f64 {
        format!("{:.0} MiB", b / (1u64 << 20) as f64)
    } else {
        format!("{:.0} KiB", b / 1024.0)
    }
}

/// Parses a memory size: bytes, or a number with a suffix `K`, `M`, `G` or `T` (powers of 1024; `KB`, `KiB`
/// and lower case are accepted too), e.g. `2G`, `512M`, `1.5G`.
pub fn parse_size(text: &str) -> std::result::Result<u64, String> {
    let t = text.trim();
    let split = t.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(t.len());
    let (number, unit) = t.split_at(split);
    let scale: u64 = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 1,
        "k" | "kb" | "kib" => 1 << 10,
        "m" | "mb" | "mib" => 1 << 20,
        "g" | "gb" | "gib" => 1 << 30,
        "t" | "tb" | "tib" => 1 << 40,
        _ => {
            return Err(format!(
                "`{text}` is not a memory size: write bytes or a number with K, M or G, e.g. 2G"
            ));
        }
    };
    let value: f64 = number.parse().map_err(|_| {
        format!("`{text}` is not a memory size: write bytes or a number with K, M or G, e.g. 2G")
    })?;
    let bytes = value * scale as f64;
    if !(bytes.is_finite() && bytes >= 1.0 && bytes < 2f64.powi(63)) {
        return Err(format!("`{text}` is not a usable memory size: give at least 1 byte, e.g. 512M"));
    }
    Ok(bytes as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_with_binary_suffixes() {
        assert_eq!(parse_size("2G"), Ok(2 << 30));
        assert_eq!(parse_size("512M"), Ok(512 << 20));
        assert_eq!(parse_size("100k"), Ok(100 << 10));
        assert_eq!(parse_size("1.5GiB"), Ok(3 << 29));
        assert_eq!(parse_size("4096"), Ok(4096));
        for bad in ["", "G", "2X", "-1G", "0", "1e3", "2 G B"] {
            assert!(parse_size(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn estimates_over_the_smallest_limit_are_refused_with_both_figures() {
        let estimate = Estimate {
            bytes: 3 << 30,
            what: "a relief of 8192 × 7986 cells".into(),
            advice: "lower --resolution".into(),
        };
        let limits =
            [MemoryLimit::new(8 << 30, "the free memory"), MemoryLimit::new(2 << 30, "--max-memory")];
        let e = check(&estimate, &limits).unwrap_err();
        assert!(e.is_bad_input());
        let text = e.to_string();
        for part in ["3.0 GiB", "2.0 GiB", "--max-memory", "lower --resolution", "8192 × 7986"] {
            assert!(text.contains(part), "{text}");
        }
        let report = check(&Estimate { bytes: 1 << 30, ..estimate.clone() }, &limits).unwrap();
        assert_eq!(report.limit_bytes, Some(2 << 30));
        assert_eq!(check(&estimate, &[]).unwrap().limit_bytes, None);
    }

    #[test]
    fn estimates_grow_with_the_grid() {
        assert!(relief_bytes(4 << 20, false, false) > 3 * relief_bytes(1 << 20, false, false));
        assert!(relief_bytes(1 << 20, true, true) > relief_bytes(1 << 20, false, false));
        assert!(preview_bytes(1 << 20, false, 1 << 20, None) > preview_bytes(1 << 20, false, 0, None));
        assert!(preview_bytes(1 << 20, false, 0, None) > preview_bytes(1 << 20, false, 0, Some(1000)));
        // A top of noise, a vertex per cell, needs far more than the grid.
        assert!(height_map_print_bytes(4 << 20, 4 << 20) > 5 * height_map_print_bytes(4 << 20, 10_000));
        assert_eq!(format_bytes(140 << 20), "140 MiB");
    }
}
