//! Previews: the relief (or any mesh) rendered from a sweep of viewing angles about the vertical axis, a
//! contact sheet with the source animation's poses above the relief's views and the heat maps of w and λ,
//! and the self-occlusion diagnostics (DESIGN §4.9).

pub mod font;
pub mod guide;
mod occlusion;
pub mod viewer;

pub use font::{draw_text, text_height, text_width};
pub use occlusion::{
    AREA_SCAN_STEP_DEGREES, OcclusionOptions, OcclusionReport, ViewSide, hidden_share, occlusion_onset,
    occlusion_onset_with,
};

use crate::error::{Error, ErrorKind, Result};
use crate::heatmap::{ColorScale, heat_map};
use crate::heightfield::HeightField;
use crate::io::image::RgbImage;
use crate::math::{Real, Vec3};
use crate::mesh::{Animation, Mesh};
use crate::relief::Relief;
use crate::render::{
    Camera, DecimateOptions, Decimation, Light, Projection, RenderMesh, RenderOptions, decimate_height_field,
    render,
};

/// Options of [`preview_relief`] and [`preview_mesh`].
#[non_exhaustive]
#[derive(Clone, Debug)]
pub struct PreviewOptions {
    /// Viewing angles of the sweep about the vertical axis, in degrees. Default value: −30° to 30° by 5°.
    pub angles: Vec<Real>,
    /// Elevation of the viewer, in degrees. Default value: 0.
    pub pitch_degrees: Real,
    /// Frame width and height in pixels. Default value: 512.
    pub size: usize,
    /// Width and height of a contact-sheet cell in pixels. Default value: 256.
    pub sheet_cell: usize,
    /// The projection. Default value: orthographic.
    pub projection: Projection,
    /// The light. Default value: [`Light::default_preview`] (fixed in the room, from the upper left).
    pub light: Light,
    /// Anti-aliasing samples per pixel along each axis. Default value: 2.
    pub supersampling: usize,
    /// A heat map of the motion model's residual per cell (a relief folder's `heat_residual.png`), shown
    /// beside the heat maps of w and λ on a relief's contact sheet. Default value: `None`.
    pub residual_map: Option<RgbImage>,
    /// A relief is rendered from a decimation of its grid ([`decimate_height_field`]) within this
    /// fraction of a frame's pixel (its height at the target), shaded from the grid; `None` renders every
    /// cell. Default value: [`PreviewOptions::DECIMATION_ERROR_PX`].
    pub decimation_error_px: Option<Real>,
    /// The print's real size, for a relief's viewing guide. Default value: 100 mm tall.
    pub real_size: viewer::RealSize,
    /// The self-occlusion measures' options (the share of the visible area for the area onset).
    pub occlusion: OcclusionOptions,
}

impl PreviewOptions {
    /// The default decimation error, in pixels of the frame: a quarter (a surface point moves less than a
    /// quarter of a pixel on the screen, at any angle of the sweep, where its height moves by that much).
    pub const DECIMATION_ERROR_PX: Real = 0.25;

    /// Sets the decimation error in pixels (`None`: every cell is rendered).
    pub fn with_decimation(mut self, error_px: Option<Real>) -> Self {
        self.decimation_error_px = error_px;
        self
    }

    /// The default sweep: −30° to 30° by 5°.
    pub fn default_angles() -> Vec<Real> {
        (-6..=6).map(|k| 5.0 * k as Real).collect()
    }

    /// Sets the angles.
    pub fn with_angles(mut self, angles: Vec<Real>) -> Self {
        self.angles = angles;
        self
    }

    /// Sets the frame size.
    pub fn with_size(mut self, size: usize) -> Self {
        self.size = size;
        self
    }

    /// Sets the residual heat map shown on a relief's contact sheet.
    pub fn with_residual_map(mut self, map: Option<RgbImage>) -> Self {
        self.residual_map = map;
        self
    }

    /// Sets the share of the visible area whose hiding marks the area onset of self-occlusion.
    pub fn with_hidden_share(mut self, share: Real) -> Self {
        self.occlusion = self.occlusion.with_hidden_share(share);
        self
    }

    /// Sets the contact sheet's cell size.
    pub fn with_sheet_cell(mut self, size: usize) -> Self {
        self.sheet_cell = size;
        self
    }
}

impl Default for PreviewOptions {
    fn default() -> Self {
        PreviewOptions {
            angles: Self::default_angles(),
            pitch_degrees: 0.0,
            size: 512,
            sheet_cell: 256,
            projection: Projection::Orthographic,
            light: Light::default_preview(),
            supersampling: 2,
            residual_map: None,
            decimation_error_px: Some(Self::DECIMATION_ERROR_PX),
            real_size: viewer::RealSize::HeightMm(100.0),
            occlusion: OcclusionOptions::default(),
        }
    }
}

/// Parses a sweep `FROM:TO:STEP` in degrees (e.g. `-30:30:5`) or a comma-separated list (`-20,0,20`).
pub fn parse_angles(text: &str) -> Result<Vec<Real>> {
    let bad = |why: &str| {
        Error::new(
            ErrorKind::InvalidOptions,
            format!(
                "angles `{text}`: {why} (write FROM:TO:STEP in degrees, e.g. -30:30:5, or a list such as -20,0,20)"
            ),
        )
    };
    let number =
        |s: &str| s.trim().parse::<Real>().ok().filter(|v| v.is_finite()).ok_or_else(|| bad("not a number"));
    let angles: Vec<Real> = if text.contains(':') {
        let parts: Vec<&str> = text.split(':').collect();
        if parts.len() != 3 {
            return Err(bad("three numbers are needed"));
        }
        let (from, to, step) = (number(parts[0])?, number(parts[1])?, number(parts[2])?);
        if step <= 0.0 {
            return Err(bad("the step must be positive"));
        }
        let count = ((to - from) / step + 1e-9).floor();
        if !(0.0..=720.0).contains(&count) {
            return Err(bad("FROM must not exceed TO, and at most 720 steps"));
        }
        (0..=count as usize).map(|k| from + k as Real * step).collect()
    } else {
        text.split(',').map(number).collect::<Result<_>>()?
    };
    if angles.is_empty() {
        return Err(bad("no angle"));
    }
    if angles.iter().any(|a| a.abs() >= 90.0) {
        return Err(bad("angles must lie strictly between -90 and 90 degrees"));
    }
    Ok(angles)
}

/// One rendered view of a sweep.
#[derive(Clone, Debug)]
pub struct Frame {
    /// The viewing angle about the vertical axis, in degrees.
    pub angle_degrees: Real,
    /// The picture.
    pub image: RgbImage,
}

/// What a preview measured.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PreviewReport {
    /// The sweep's angles, in degrees.
    pub angles: Vec<Real>,
    /// Frame size in pixels.
    pub size: usize,
    /// Triangles rendered per frame.
    pub triangle_count: usize,
    /// The decimation of a relief's grid that was rendered (`None`: every cell, or a mesh).
    pub decimation: Option<DecimationReport>,
    /// Self-occlusion onsets (reliefs only).
    pub occlusion: Option<OcclusionReport>,
    /// How to show the piece at its real size (reliefs only).
    pub guide: Option<guide::ViewingGuide>,
}

/// The decimation a relief's preview rendered.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct DecimationReport {
    /// The error asked for, in pixels of a frame.
    pub error_px: Real,
    /// The error asked for, in the relief's units.
    pub asked_error: Real,
    /// The largest vertical distance left between a cell centre and the rendered surface.
    pub max_error: Real,
    /// Triangles of the full grid (two per cell), for comparison.
    pub grid_triangle_count: usize,
}

/// A preview: the sweep's frames, the contact sheet and the report.
#[derive(Clone, Debug)]
pub struct Preview {
    /// One frame per angle, in order.
    pub frames: Vec<Frame>,
    /// Poses (if given) above the relief's views, the heat maps of w and λ beside the front view.
    pub contact_sheet: RgbImage,
    /// The figures.
    pub report: PreviewReport,
}

/// What a preview whose frames went one by one to a caller gives at its end: the contact sheet and the report.
#[derive(Clone, Debug)]
pub struct PreviewSheet {
    /// Poses (if given) above the relief's views, the heat maps of w and λ beside the front view.
    pub contact_sheet: RgbImage,
    /// The figures.
    pub report: PreviewReport,
}

impl Preview {
    /// Runs a preview that hands out its frames, collecting them.
    fn collect(
        run: impl FnOnce(&mut dyn FnMut(Frame) -> Result<()>) -> Result<PreviewSheet>,
    ) -> Result<Self> {
        let mut frames = Vec::new();
        let sheet = run(&mut |f| {
            frames.push(f);
            Ok(())
        })?;
        Ok(Preview { frames, contact_sheet: sheet.contact_sheet, report: sheet.report })
    }
}

fn check(options: &PreviewOptions) -> Result<()> {
    if options.angles.is_empty() || options.angles.iter().any(|a| !a.is_finite() || a.abs() >= 90.0) {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            "preview angles must be finite, strictly between -90° and 90°",
        ));
    }
    if !(16..=8192).contains(&options.size) || !(16..=4096).contains(&options.sheet_cell) {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            "preview sizes must be 16 to 8192 pixels (sheet cells 16 to 4096)",
        ));
    }
    Ok(())
}

fn camera_for(lo: Vec3, hi: Vec3, options: &PreviewOptions) -> Camera {
    let centre = (lo + hi) * 0.5;
    // Frame the larger of the width and height with a small margin, the same for every angle.
    let half = 0.5 * (hi.x - lo.x).max(hi.y - lo.y).max(hi.z - lo.z) * 1.08;
    Camera { projection: options.projection, ..Camera::orthographic(centre, half.max(1e-9)) }
}

/// Renders the sweep's frames one at a time, each handed to `on_frame` before the next is rendered.
fn sweep(
    mesh: &RenderMesh,
    camera: &Camera,
    size: usize,
    options: &PreviewOptions,
    on_frame: &mut dyn FnMut(Frame) -> Result<()>,
) -> Result<()> {
    let render_options = RenderOptions::default()
        .with_size(size, size)
        .with_light(options.light)
        .with_supersampling(options.supersampling);
    for &a in &options.angles {
        let image = render(mesh, &camera.with_angles(a, options.pitch_degrees), &render_options).image;
        on_frame(Frame { angle_degrees: a, image })?;
    }
    Ok(())
}

/// The sweep's frames, collected.
fn sweep_frames(mesh: &RenderMesh, camera: &Camera, size: usize, options: &PreviewOptions) -> Vec<Frame> {
    let mut frames = Vec::with_capacity(options.angles.len());
    sweep(mesh, camera, size, options, &mut |f| {
        frames.push(f);
        Ok(())
    })
    .expect("collecting frames cannot fail");
    frames
}

/// The label of an angle: `-30°`, `0°`, `+5°`.
pub fn angle_label(a: Real) -> String {
    let r = (a * 10.0).round() / 10.0;
    let text = if r.fract() == 0.0 { format!("{}", r as i64) } else { format!("{r:.1}") };
    if r > 0.0 { format!("+{text}°") } else { format!("{text}°") }
}

/// Renders the preview of a relief: the sweep, and a contact sheet with the source poses (when the
/// animation is given) above the relief's views and its heat maps.
///
/// This keeps every frame; [`preview_relief_each`] hands out each frame as soon as it is rendered, and
/// [`preview_relief_owned`] also takes the relief, which needs the least memory.
pub fn preview_relief(
    relief: &Relief,
    animation: Option<&Animation>,
    options: &PreviewOptions,
) -> Result<Preview> {
    Preview::collect(|on_frame| preview_relief_each(relief, animation, options, on_frame))
}

/// [`preview_relief`] with each frame of the sweep handed to `on_frame` as soon as it is rendered (to be
/// encoded and written before the next one is rendered; an error from it stops the preview), the contact
/// sheet and the report returned at the end.
pub fn preview_relief_each(
    relief: &Relief,
    animation: Option<&Animation>,
    options: &PreviewOptions,
    on_frame: &mut dyn FnMut(Frame) -> Result<()>,
) -> Result<PreviewSheet> {
    check(options)?;
    let figures = relief_figures(relief, options)?;
    preview_field(&relief.field, figures, animation, options, on_frame)
}

/// [`preview_relief_each`] on a relief it takes.
///
/// The heat maps and the occlusion onsets are formed first, then the relief's weights and λ are dropped, so
/// that the renders hold only the heights, the mask, the albedo, the decimation and one frame.
pub fn preview_relief_owned(
    relief: Relief,
    animation: Option<&Animation>,
    options: &PreviewOptions,
    on_frame: &mut dyn FnMut(Frame) -> Result<()>,
) -> Result<PreviewSheet> {
    check(options)?;
    let figures = relief_figures(&relief, options)?;
    let Relief { mut field, .. } = relief;
    field.weight = Vec::new();
    preview_field(&field, figures, animation, options, on_frame)
}

/// The bounds of a height field's surface over its whole grid (the cell centres, heights and the plane), as
/// [`RenderMesh::bounds`] gives them for [`RenderMesh::from_height_field`].
pub fn field_bounds(field: &HeightField) -> (Vec3, Vec3) {
    let g = field.grid;
    let (x0, y0) = g.center(g.height.saturating_sub(1), 0);
    let (x1, y1) = g.center(0, g.width.saturating_sub(1));
    let f = |v: Real| v as f32 as Real;
    let (mut zlo, mut zhi) = (Real::INFINITY, Real::NEG_INFINITY);
    for &z in &field.height {
        zlo = zlo.min(f(z));
        zhi = zhi.max(f(z));
    }
    (Vec3::new(f(x0), f(y0), zlo), Vec3::new(f(x1), f(y1), zhi))
}

/// About how many vertices the decimation of a relief's preview will have, or `None` where the preview
/// draws every cell (before the preview runs: for the memory budget).
pub fn decimated_vertices(field: &HeightField, options: &PreviewOptions) -> Option<usize> {
    let (lo, hi) = field_bounds(field);
    let camera = camera_for(lo, hi, options);
    let error = options.decimation_error_px? * 2.0 * camera.half_height / options.size.max(1) as Real;
    let g = field.grid;
    if g.width < 2 || g.height < 2 || !(error.is_finite() && error > 0.0) {
        return None;
    }
    let vertices = crate::solid::estimate_top_vertices(field, error);
    (vertices <= g.cell_count() / 4).then_some(vertices)
}

/// The decimation of a relief's grid for frames of `size` pixels seen by `camera`, within `error_px` of a
/// pixel; `None` where every cell is cheaper to draw (a grid under 2 × 2, or a surface that needs a vertex
/// at most cells).
pub fn decimate_for_view(
    field: &HeightField,
    camera: &Camera,
    size: usize,
    error_px: Real,
) -> Result<Option<(Decimation, DecimationReport)>> {
    let g = field.grid;
    let error = error_px * 2.0 * camera.half_height / size.max(1) as Real;
    if g.width < 2 || g.height < 2 || !(error.is_finite() && error > 0.0) {
        return Ok(None);
    }
    if crate::solid::estimate_top_vertices(field, error) > g.cell_count() / 4 {
        return Ok(None);
    }
    let decimation = decimate_height_field(field, &DecimateOptions::new(error))?;
    let report = DecimationReport {
        error_px,
        asked_error: error,
        max_error: decimation.max_error,
        grid_triangle_count: 2 * (g.width - 1) * (g.height - 1),
    };
    Ok(Some((decimation, report)))
}

/// What a relief's preview shows besides its renders: the heat maps of w and λ fitted to a sheet cell, and the
/// self-occlusion onsets.
struct ReliefFigures {
    heat_w: RgbImage,
    heat_lambda: RgbImage,
    occlusion: OcclusionReport,
    guide: guide::ViewingGuide,
}

fn relief_figures(relief: &Relief, options: &PreviewOptions) -> Result<ReliefFigures> {
    let field = &relief.field;
    let g = &field.grid;
    let cell = options.sheet_cell;
    let heat_w = heat_map(g, &field.weight, &field.mask, ColorScale::Sequential, 0.0, 1.0);
    let heat_w = fit(&heat_w, cell);
    let heat_l = heat_map(g, &relief.lambda, &field.mask, ColorScale::Diverging, -1.0, 1.0);
    let occlusion = occlusion_onset_with(field, &options.occlusion);
    let guide = viewer::relief_guide(field, options.real_size, Some(&occlusion))?;
    Ok(ReliefFigures { heat_w, heat_lambda: fit(&heat_l, cell), occlusion, guide })
}

/// The sweep (each frame handed to `on_frame`) and the contact sheet of a relief's field.
fn preview_field(
    field: &HeightField,
    figures: ReliefFigures,
    animation: Option<&Animation>,
    options: &PreviewOptions,
    on_frame: &mut dyn FnMut(Frame) -> Result<()>,
) -> Result<PreviewSheet> {
    let (lo, hi) = field_bounds(field);
    let camera = camera_for(lo, hi, options);
    let decimation = match options.decimation_error_px {
        Some(px) => decimate_for_view(field, &camera, options.size, px)?,
        None => None,
    };
    let mesh = match &decimation {
        Some((d, _)) => RenderMesh::from_decimation(d, field),
        None => RenderMesh::from_height_field(field),
    };
    let triangle_count = mesh.triangles.len();
    sweep(&mesh, &camera, options.size, options, on_frame)?;
    let cell = options.sheet_cell;
    let mut rows: Vec<Vec<(String, RgbImage)>> = Vec::new();
    if let Some(animation) = animation {
        rows.push(pose_row(animation, options));
    }
    let shown = pick(&options.angles, 7);
    let small = PreviewOptions { angles: shown.clone(), ..options.clone() };
    let views = sweep_frames(&mesh, &camera, cell, &small);
    drop(mesh);
    rows.push(
        views.into_iter().map(|f| (format!("relief {}", angle_label(f.angle_degrees)), f.image)).collect(),
    );
    rows.push(vec![
        ("w (0 to 1)".to_string(), figures.heat_w),
        ("λ (-1 to 1)".to_string(), figures.heat_lambda),
    ]);
    if let (Some(map), Some(row)) = (&options.residual_map, rows.last_mut()) {
        row.push(("residual (0 to 0.2)".to_string(), fit(map, cell)));
    }
    let report = PreviewReport {
        angles: options.angles.clone(),
        size: options.size,
        triangle_count,
        decimation: decimation.map(|d| d.1),
        guide: Some(figures.guide),
        occlusion: Some(figures.occlusion),
    };
    Ok(PreviewSheet { contact_sheet: contact_sheet(&rows, cell), report })
}

/// The contact sheet's row of the source animation: the rest mesh and each pose.
pub(crate) fn pose_row(animation: &Animation, options: &PreviewOptions) -> Vec<(String, RgbImage)> {
    let cell = options.sheet_cell;
    let rest = animation.rest();
    let mut lo = Vec3::repeat(Real::INFINITY);
    let mut hi = Vec3::repeat(Real::NEG_INFINITY);
    for p in std::iter::once(rest.positions()).chain(animation.poses().iter().map(|p| &p.positions[..])) {
        for v in p {
            lo = lo.inf(v);
            hi = hi.sup(v);
        }
    }
    let pose_camera = camera_for(lo, hi, options);
    let render_options = RenderOptions::default().with_size(cell, cell).with_light(options.light);
    let mut row =
        vec![("rest".to_string(), render(&RenderMesh::from_mesh(rest), &pose_camera, &render_options).image)];
    for (k, pose) in animation.poses().iter().enumerate() {
        let m = RenderMesh::from_positions(rest, &pose.positions);
        row.push((format!("pose {}", k + 1), render(&m, &pose_camera, &render_options).image));
    }
    row
}

/// Renders the preview of any mesh: the sweep and a contact sheet of a few of its views.
pub fn preview_mesh(mesh: &Mesh, options: &PreviewOptions) -> Result<Preview> {
    Preview::collect(|on_frame| preview_mesh_each(mesh, options, on_frame))
}

/// [`preview_mesh`] with each frame of the sweep handed to `on_frame` as soon as it is rendered.
pub fn preview_mesh_each(
    mesh: &Mesh,
    options: &PreviewOptions,
    on_frame: &mut dyn FnMut(Frame) -> Result<()>,
) -> Result<PreviewSheet> {
    check(options)?;
    let render_mesh = RenderMesh::from_mesh(mesh);
    let (lo, hi) = mesh.bounds();
    let camera = camera_for(lo, hi, options);
    sweep(&render_mesh, &camera, options.size, options, on_frame)?;
    let small = PreviewOptions { angles: pick(&options.angles, 7), ..options.clone() };
    let views = sweep_frames(&render_mesh, &camera, options.sheet_cell, &small);
    let rows = vec![views.into_iter().map(|f| (angle_label(f.angle_degrees), f.image)).collect()];
    let report = PreviewReport {
        angles: options.angles.clone(),
        size: options.size,
        triangle_count: mesh.triangle_count(),
        decimation: None,
        occlusion: None,
        guide: None,
    };
    Ok(PreviewSheet { contact_sheet: contact_sheet(&rows, options.sheet_cell), report })
}

/// At most `n` angles, evenly spread, always with the first and last.
fn pick(angles: &[Real], n: usize) -> Vec<Real> {
    if angles.len() <= n {
        return angles.to_vec();
    }
    (0..n).map(|k| angles[(k * (angles.len() - 1) + (n - 1) / 2) / (n - 1)]).collect()
}

/// Scales a picture to fit a `cell × cell` square (box filter when shrinking, nearest when growing),
/// centred on white.
pub fn fit(image: &RgbImage, cell: usize) -> RgbImage {
    let scale = (cell as Real / image.width as Real).min(cell as Real / image.height as Real);
    let (w, h) =
        (((image.width as Real * scale) as usize).max(1), ((image.height as Real * scale) as usize).max(1));
    let (ox, oy) = ((cell - w.min(cell)) / 2, (cell - h.min(cell)) / 2);
    let mut out = RgbImage { width: cell, height: cell, pixels: vec![[255; 3]; cell * cell] };
    for y in 0..h.min(cell) {
        for x in 0..w.min(cell) {
            // The source box of this pixel.
            let (x0, x1) = (
                (x as Real / scale) as usize,
                (((x + 1) as Real / scale) as usize).max((x as Real / scale) as usize + 1),
            );
            let (y0, y1) = (
                (y as Real / scale) as usize,
                (((y + 1) as Real / scale) as usize).max((y as Real / scale) as usize + 1),
            );
            let mut sum = [0u32; 3];
            let mut n = 0u32;
            for sy in y0..y1.min(image.height) {
                for sx in x0..x1.min(image.width) {
                    let p = image.pixels[sy * image.width + sx];
                    for c in 0..3 {
                        sum[c] += p[c] as u32;
                    }
                    n += 1;
                }
            }
            if n > 0 {
                out.pixels[(y + oy) * cell + x + ox] = sum.map(|v| ((v + n / 2) / n) as u8);
            }
        }
    }
    out
}

/// Lays labelled cells out in rows on a white sheet.
fn contact_sheet(rows: &[Vec<(String, RgbImage)>], cell: usize) -> RgbImage {
    let scale = if cell >= 192 { 2 } else { 1 };
    let label = text_height(scale) as usize + 8;
    let pad = 8;
    let columns = rows.iter().map(Vec::len).max().unwrap_or(1).max(1);
    let width = pad + columns * (cell + pad);
    let height = pad + rows.len() * (cell + label + pad);
    let Some(mut pixmap) = tiny_skia::Pixmap::new(width as u32, height as u32) else {
        return RgbImage { width: 1, height: 1, pixels: vec![[255; 3]] };
    };
    pixmap.fill(tiny_skia::Color::WHITE);
    for (r, row) in rows.iter().enumerate() {
        for (c, (text, image)) in row.iter().enumerate() {
            let x = pad + c * (cell + pad);
            let y = pad + r * (cell + label + pad);
            let tx = x + (cell.saturating_sub(text_width(text, scale) as usize)) / 2;
            draw_text(&mut pixmap, tx as f32, (y + 2) as f32, scale, text, [40, 40, 40]);
            blit(&mut pixmap, image, x, y + label);
        }
    }
    let pixels = pixmap.pixels().iter().map(|p| [p.red(), p.green(), p.blue()]).collect();
    RgbImage { width, height, pixels }
}

/// Copies an opaque picture into a pixmap at `(x, y)`, clipped.
fn blit(pixmap: &mut tiny_skia::Pixmap, image: &RgbImage, x: usize, y: usize) {
    let (pw, ph) = (pixmap.width() as usize, pixmap.height() as usize);
    let data = pixmap.pixels_mut();
    for sy in 0..image.height.min(ph.saturating_sub(y)) {
        for sx in 0..image.width.min(pw.saturating_sub(x)) {
            let p = image.pixels[sy * image.width + sx];
            if let Some(c) = tiny_skia::ColorU8::from_rgba(p[0], p[1], p[2], 255).premultiply().into() {
                data[(y + sy) * pw + x + sx] = c;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angles_parse() {
        assert_eq!(parse_angles("-30:30:15").unwrap(), vec![-30.0, -15.0, 0.0, 15.0, 30.0]);
        assert_eq!(parse_angles("-20, 0,20").unwrap(), vec![-20.0, 0.0, 20.0]);
        for bad in ["", "a:b:c", "0:10:0", "10:0:5", "-95:0:5", "1:2"] {
            assert!(parse_angles(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn labels_and_picks() {
        assert_eq!(angle_label(-30.0), "-30°");
        assert_eq!(angle_label(5.0), "+5°");
        assert_eq!(angle_label(0.0), "0°");
        assert_eq!(
            pick(&PreviewOptions::default_angles(), 7),
            vec![-30.0, -20.0, -10.0, 0.0, 10.0, 20.0, 30.0]
        );
    }
}
