//! The syntactic layer of the command line: flags only, no I/O.

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// hollowface: make a static object that seems to move as you walk past it (the hollow-face illusion).
#[derive(Debug, Parser)]
#[command(name = "hollowface", version, about, long_about = None)]
pub struct Cli {
    /// Print the full report as JSON on standard output.
    #[arg(long, global = true)]
    pub json: bool,
    /// Print nothing but errors on standard error.
    #[arg(short, long, global = true)]
    pub quiet: bool,
    /// The most memory a run may use, e.g. 2G or 512M (K, M, G: powers of 1024; also HOLLOWFACE_MAX_MEMORY). A run whose estimated peak exceeds it, or the free memory, `ulimit -v` or the cgroup's limit, is refused before it starts.
    #[arg(long, global = true, value_name = "SIZE", value_parser = hollowface::budget::parse_size)]
    pub max_memory: Option<u64>,
    /// The command.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Make a self-moving relief from a rest mesh and example poses (or per-vertex weights).
    #[command(
        after_help = "Example:\n  hollowface relief --mesh bunny.obj --pose turn1.obj --pose turn2.obj -o bunny-relief\n  hollowface relief --mesh face.obj --weights face_weights.txt --mode flat -o face-relief"
    )]
    Relief(ReliefArgs),
    /// Render a relief folder (or any OBJ mesh) from a sweep of viewing angles: PNG frames, a contact sheet and a GIF.
    #[command(
        after_help = "Example:\n  hollowface preview bunny-relief --angles -30:30:5 -o bunny-preview\n  hollowface preview model.obj --angles -45,0,45 -o model-preview"
    )]
    Preview(PreviewArgs),
    /// Fit a relief (or a greyscale height map PNG) to a printer: real size, compressed depth, watertight STL or 3MF.
    #[command(
        after_help = "Example:\n  hollowface print bunny-relief --profile prusa-mk4 --height-mm 120 -o bunny.stl\n  hollowface print face-relief --profile bambu-x1c --height-mm 120 --colours 4 -o face.3mf\n  hollowface print face-relief --profile canvas-oil --height-mm 200 --depth-mm 5 -o face.stl\n  hollowface print heightmap.png --profile bambu-a1 --width-mm 150 --depth-mm 4 -o lithophane.stl"
    )]
    Print(PrintArgs),
    /// Make a flat print of a flat-mode relief: a poster at true size on paper, only the moving regions raised as small inserts.
    #[command(
        after_help = "Example:\n  hollowface relief --mesh face.obj --pose smile.obj --mode flat -o face-relief\n  hollowface flat face-relief --paper a4 --height-mm 250 -o face-flat"
    )]
    Flat(FlatArgs),
    /// Unfold a relief or a mesh into papercraft nets: SVG pages with cut, fold and label layers, and a JSON net.
    #[command(
        after_help = "Example:\n  hollowface papercraft bunny-relief --paper a4 --faces 500 --size-mm 150 -o bunny-paper\n  hollowface papercraft model.obj --paper letter --size-mm 120 -o model-paper"
    )]
    Papercraft(PapercraftArgs),
    /// Make a self-moving relief from a painted portrait: a face space fitted to its landmarks, its smile and eyes as poses.
    #[command(
        after_help = "Example:\n  hollowface portrait monalisa.jpg --landmarks monalisa.pts --face-space sfm_shape_3448.bin \\\n      --blendshapes expression_blendshapes_3448.bin --landmark-map ibug_to_sfm.txt \\\n      --contours sfm_model_contours.json --smile --eyes -o monalisa"
    )]
    Portrait(PortraitArgs),
    /// Inspect a face space, convert it between the eos `.bin` format and hollowface's own, or write a face of it as OBJ.
    #[command(
        name = "face-space",
        after_help = "Example:\n  hollowface face-space sfm_shape_3448.bin --blendshapes expression_blendshapes_3448.bin -o sfm.hfs\n  hollowface face-space sfm.hfs --obj mean.obj\n  hollowface face-space sfm.hfs --expression happiness=1 --obj smile.obj"
    )]
    FaceSpace(FaceSpaceArgs),
    /// List the shipped printer and surface profiles (or check a profile file of your own).
    #[command(after_help = "Example:\n  hollowface profiles\n  hollowface profiles --check my-printer.toml")]
    Profiles(ProfilesArgs),
    /// Run the built-in example: the Stanford bunny turning its head (no input files needed).
    #[command(after_help = "Example:\n  hollowface demo -o hollowface-demo")]
    Demo(DemoArgs),
}

/// λ from the weights.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum ModeArg {
    /// λ = 1 − 2w: a 3-D object whose moving parts are hollow (eq. 3).
    Object,
    /// λ = −w: a flat print where only the moving parts leave the plane (eq. 9).
    Flat,
}

/// Options shared by the commands that build a relief.
#[derive(Debug, Args)]
pub struct ReliefTuning {
    /// How λ follows from the motion weight w.
    #[arg(long, value_enum, default_value = "object")]
    pub mode: ModeArg,
    /// Grid cells along the longer side.
    #[arg(long, default_value_t = hollowface::heightfield::RasterOptions::DEFAULT_RESOLUTION)]
    pub resolution: usize,
    /// Gaps in the mesh seen from the front (cracks, nearly closed lips) whose mean width is at most this
    /// fraction of the object's size are covered from their rim instead of left as holes to the background
    /// plane, which would pull the relief into a pit; 0 keeps every gap open.
    #[arg(long, value_name = "FRACTION", default_value_t = hollowface::heightfield::RasterOptions::DEFAULT_MAX_HOLE_WIDTH)]
    pub fill_gaps: f64,
    /// Relative residual at which the Poisson solve stops.
    #[arg(long, default_value_t = 1e-8)]
    pub tolerance: f64,
    /// Slopes steeper than this (unitless) count as occlusion jumps, and are flattened, where the edges before
    /// and after them rise in their direction by less than a third of their slope (not a steep rim).
    #[arg(long, default_value_t = hollowface::gradient::GradientOptions::DEFAULT_DISCONTINUITY_SLOPE)]
    pub discontinuity_slope: f64,
    /// Turn the mesh about the vertical (Y) axis before viewing it from +Z, in degrees (for meshes that face elsewhere).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub yaw: f64,
    /// Then tilt it about the horizontal (X) axis, in degrees (positive tips the top towards the viewer).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub pitch: f64,
    /// Flat mode: weights at or below this count as no motion, so their cells stay exactly on the plane.
    #[arg(long, default_value_t = hollowface::relief::ReliefOptions::DEFAULT_WEIGHT_THRESHOLD)]
    pub weight_threshold: f64,
    /// A face space (eos/Surrey `.bin` or hollowface's own format): pull the relief towards the closest face (eqs. 6, 7, 10, 11).
    #[arg(long, value_name = "FILE")]
    pub face_space: Option<PathBuf>,
    /// Expression blendshapes of the face space (eos `.bin`), kept with it.
    #[arg(long, value_name = "FILE", requires = "face_space")]
    pub blendshapes: Option<PathBuf>,
    /// Landmarks of the rest mesh for placing the face space: `IBUG VERTEX` per line (default: by vertex correspondence when the mesh is an instance of the face space, else ICP).
    #[arg(long, value_name = "FILE", requires = "landmark_map")]
    pub face_landmarks: Option<PathBuf>,
    /// The face space's iBUG-68 landmark map (eos' `ibug_to_sfm.txt` for the Surrey model).
    #[arg(long, value_name = "FILE", requires = "face_space")]
    pub landmark_map: Option<PathBuf>,
    /// How strongly the face space pulls (eq. 7; the paper's range is 0.1 to 0.3; 0 turns the prior off).
    #[arg(long, default_value_t = hollowface::face::DeformOptions::DEFAULT_ALPHA, requires = "face_space")]
    pub alpha: f64,
    /// Samples along the longer side of the relief mesh written as OBJ (0 = every cell).
    #[arg(long, default_value_t = hollowface::heightfield::GridMeshOptions::DEFAULT_MAX_RESOLUTION)]
    pub mesh_resolution: usize,
    /// Motion weight options.
    #[command(flatten)]
    pub weights: WeightsTuning,
}

/// How the motion weights are solved from the poses.
#[derive(Debug, Args)]
pub struct WeightsTuning {
    /// The most rigid parts that move on their own (the still body not counted); 1 is the paper's single motion per pose.
    #[arg(long, default_value_t = hollowface::weights::WeightsOptions::DEFAULT_MAX_PARTS)]
    pub max_parts: usize,
    /// Smoothness of the weights over the mesh, per unit of residual variance (noise-free poses are not smoothed; 0: off).
    #[arg(long, default_value_t = hollowface::weights::WeightsOptions::DEFAULT_SMOOTHNESS)]
    pub weight_smoothness: f64,
}

/// `hollowface relief`.
#[derive(Debug, Args)]
pub struct ReliefArgs {
    /// The rest mesh (OBJ), facing +Z with Y up; or a glTF scene (.gltf, .glb) whose clip gives the poses.
    #[arg(long, value_name = "REST.obj|.glb")]
    pub mesh: PathBuf,
    /// An example pose (OBJ with the rest mesh's vertices in the same order); repeat for several.
    #[arg(long = "pose", value_name = "POSE.obj")]
    pub poses: Vec<PathBuf>,
    /// Per-vertex weights (one number in [0, 1] per line, in vertex order) instead of solving them from poses.
    #[arg(long, value_name = "FILE")]
    pub weights: Option<PathBuf>,
    /// With --weights: the poses only serve the preview (without it, --weights and --pose together are an error).
    #[arg(long, requires = "weights")]
    pub poses_for_preview: bool,
    /// The output folder.
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    /// Poses from a glTF clip or a frame sequence.
    #[command(flatten)]
    pub clip: ClipArgs,
    /// Relief options.
    #[command(flatten)]
    pub tuning: ReliefTuning,
}

/// Where the example poses come from besides `--pose`: a glTF mesh's animation clip, or a frame sequence.
#[derive(Debug, Args)]
pub struct ClipArgs {
    /// Frames of an animation as OBJ files with the rest mesh's vertices: a pattern (`frames/walk_*.obj`; `*` and `?` in the file name) or a folder of .obj files, in natural order (walk_2 before walk_10).
    #[arg(long, value_name = "GLOB|DIR", conflicts_with = "poses")]
    pub pose_sequence: Option<String>,
    /// glTF: the animation clip, by name or index (default: the first).
    #[arg(long, value_name = "NAME|INDEX")]
    pub animation: Option<String>,
    /// glTF: the example poses at these times of the clip, in seconds (comma-separated).
    #[arg(long, value_name = "T1,T2,...", value_delimiter = ',', conflicts_with_all = ["pose_count", "pose_sequence"])]
    pub times: Vec<f64>,
    /// glTF clip or frame sequence: the number of example poses, those that best cover the motion (farthest-point sampling of displacements from the rest pose) [default: 3].
    #[arg(long = "poses", value_name = "N")]
    pub pose_count: Option<usize>,
    /// glTF: the rest mesh: `bind` (the scene without the clip: the bind pose, morph weights at their defaults) or `first` (the clip's pose at its first key).
    #[arg(long, value_enum, default_value = "bind")]
    pub rest: RestArg,
}

/// Which pose of a glTF is the rest mesh.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RestArg {
    /// The scene without animation: nodes as the file places them, morph weights at their defaults.
    Bind,
    /// The clip's pose at its first key time.
    First,
}

/// Options of the preview renders.
#[derive(Debug, Args)]
pub struct PreviewTuning {
    /// Viewing angles about the vertical axis, in degrees: FROM:TO:STEP or a comma-separated list.
    #[arg(long, default_value = "-30:30:5", allow_hyphen_values = true)]
    pub angles: String,
    /// Elevation of the viewer, in degrees.
    #[arg(long = "view-pitch", default_value_t = 0.0, allow_negative_numbers = true)]
    pub view_pitch: f64,
    /// Frame width and height, in pixels.
    #[arg(long, default_value_t = 512)]
    pub size: usize,
    /// Use a perspective camera with this vertical field of view, in degrees (default: orthographic).
    #[arg(long, value_name = "FOV")]
    pub perspective: Option<f64>,
    /// Milliseconds per GIF frame.
    #[arg(long, default_value_t = 120)]
    pub frame_ms: u32,
    /// Also write `viewer.html`: one self-contained page to walk past the relief in a browser (the demo
    /// always writes it).
    #[arg(long)]
    pub html: bool,
    /// The print's height in mm, for the viewer and the viewing guide (default 100, the demo's print).
    #[arg(long, value_name = "MM", conflicts_with = "width_mm")]
    pub height_mm: Option<f64>,
    /// The print's width in mm, for the viewer and the viewing guide.
    #[arg(long, value_name = "MM")]
    pub width_mm: Option<f64>,
    /// The share of the object's visible area (0 to 1; the background plane not counted) whose hiding marks
    /// the area onset of self-occlusion.
    #[arg(long, default_value_t = hollowface::preview::OcclusionOptions::DEFAULT_HIDDEN_SHARE)]
    pub hidden_share: f64,
}

/// `hollowface preview`.
#[derive(Debug, Args)]
pub struct PreviewArgs {
    /// A relief folder written by `hollowface relief`, or a mesh (OBJ, or STL such as a printed solid).
    #[arg(value_name = "RELIEF_DIR|MESH")]
    pub input: PathBuf,
    /// The output folder.
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    /// Preview options.
    #[command(flatten)]
    pub tuning: PreviewTuning,
}

/// Options that fit a relief to a printer.
#[derive(Debug, Args)]
pub struct PrintTuning {
    /// The printer: a shipped profile's id (see `hollowface profiles`) or the path of a .toml profile.
    #[arg(long, value_name = "NAME|FILE")]
    pub profile: String,
    /// The object's height in mm.
    #[arg(long, value_name = "MM", conflicts_with_all = ["width_mm", "fit_bed"])]
    pub height_mm: Option<f64>,
    /// The object's width in mm.
    #[arg(long, value_name = "MM", conflicts_with = "fit_bed")]
    pub width_mm: Option<f64>,
    /// As large as the bed allows (the default when no size is given).
    #[arg(long)]
    pub fit_bed: bool,
    /// The relief's depth (max − min height) in mm.
    #[arg(long, value_name = "MM", conflicts_with = "depth_ratio")]
    pub depth_mm: Option<f64>,
    /// The relief's depth as a fraction of the object's height (default 1/40 = 0.025, the paper's thin face).
    #[arg(long, value_name = "R")]
    pub depth_ratio: Option<f64>,
    /// Largest vertical error of the top surface in mm (default: a slope error of at most 2.5° over the profile's nozzle or pixel, at most half a layer).
    #[arg(long, value_name = "MM")]
    pub max_error_mm: Option<f64>,
    /// Backing-plate thickness in mm (default: the profile's).
    #[arg(long, value_name = "MM")]
    pub plate_mm: Option<f64>,
    /// Flat margin of the plate around the object in mm (default 3; 0 for height maps).
    #[arg(long, value_name = "MM")]
    pub margin_mm: Option<f64>,
    /// The plate's outline: the grid's rectangle, or the object's silhouette grown by the margin.
    #[arg(long, value_enum, default_value = "rectangle")]
    pub outline: OutlineArg,
    /// How the relief is made shallower.
    #[command(flatten)]
    pub compression: CompressionTuning,
}

/// How a relief is made shallower to its depth.
#[derive(Clone, Debug, Args)]
pub struct CompressionTuning {
    /// Depth compression: `detail` keeps the fine relief (the large shape compressed by the paper's eq. 8,
    /// the detail finer than --detail-width-mm scaled by --detail-gain times what linear scaling gives it),
    /// `log` the paper's eq. 8 alone, `linear` every height alike.
    #[arg(long, value_enum, default_value = "detail")]
    pub compression: CompressionArg,
    /// The detail method's gain: the fine relief keeps about this many times the height linear scaling would
    /// leave it (lowered where the detail alone would take more than 85 % of the depth).
    #[arg(long, value_name = "K", default_value_t = 3.5)]
    pub detail_gain: f64,
    /// The detail method's base width (a Gaussian's σ) in mm: relief finer than this is detail.
    #[arg(long, value_name = "MM", default_value_t = 4.0)]
    pub detail_width_mm: f64,
    /// The detail method's rim: detail steeper than this many times its median slope is a steep rim, whose
    /// step goes to the base (flattened by eq. 8) so that it does not take the fine relief's depth; `inf`
    /// for none.
    #[arg(long, value_name = "K", default_value_t = 10.0)]
    pub detail_rim: f64,
}

impl Default for CompressionTuning {
    fn default() -> Self {
        CompressionTuning {
            compression: CompressionArg::Detail,
            detail_gain: 3.5,
            detail_width_mm: 4.0,
            detail_rim: 10.0,
        }
    }
}

/// A depth compression method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum CompressionArg {
    /// Base and detail apart: the most fine detail at a given depth.
    Detail,
    /// The paper's eq. 8.
    Log,
    /// Every height scaled alike.
    Linear,
}

/// The plate's outline.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum OutlineArg {
    /// A rectangle with the margin.
    Rectangle,
    /// The silhouette with the margin (holes filled).
    Silhouette,
}

/// `hollowface print`.
#[derive(Debug, Args)]
pub struct PrintArgs {
    /// A relief folder written by `hollowface relief`, or a greyscale height map (8- or 16-bit PNG).
    #[arg(value_name = "RELIEF_DIR|HEIGHTMAP.png")]
    pub input: PathBuf,
    /// The file to write: `.stl`, `.3mf` or `.obj` (a report `.json` goes beside it; for colour printers a
    /// textured `.obj` goes beside an STL too).
    #[arg(short, long, value_name = "OUT.stl|OUT.3mf|OUT.obj")]
    pub output: PathBuf,
    /// The output's format (default: from the extension of -o, STL for any other).
    #[arg(long, value_enum, value_name = "FORMAT")]
    pub format: Option<PrintFormat>,
    /// Colour a 3MF with this many filament colours (2 to 16), the relief's albedo quantised: each
    /// triangle's colour as a base material and as PrusaSlicer's and Bambu Studio's painted colour.
    #[arg(long, value_name = "N")]
    pub colours: Option<u32>,
    /// Printer options.
    #[command(flatten)]
    pub tuning: PrintTuning,
}

/// The format of a print.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PrintFormat {
    /// Binary STL.
    Stl,
    /// 3MF: millimetres, one object on the build plate, with colour the albedo as a texture.
    #[value(name = "3mf")]
    ThreeMf,
    /// A textured OBJ with its MTL and PNG.
    Obj,
}

/// `hollowface flat`.
#[derive(Debug, Args)]
pub struct FlatArgs {
    /// A relief folder written by `hollowface relief --mode flat`.
    #[arg(value_name = "RELIEF_DIR")]
    pub input: PathBuf,
    /// The output folder.
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    /// Flat-print options.
    #[command(flatten)]
    pub tuning: FlatTuning,
}

/// Options of a flat print.
#[derive(Debug, Args)]
pub struct FlatTuning {
    /// The paper: a shipped paper profile's id (a4, letter, a3; see `hollowface profiles`) or a .toml file.
    #[arg(long, value_name = "NAME|FILE", default_value = "a4")]
    pub paper: String,
    /// The printer of the inserts: a shipped printer profile's id or a .toml file.
    #[arg(long, value_name = "NAME|FILE", default_value = "prusa-mk4")]
    pub printer: String,
    /// The poster's height in mm (default: as large as one sheet allows; larger posters are tiled).
    #[arg(long, value_name = "MM", conflicts_with = "width_mm")]
    pub height_mm: Option<f64>,
    /// The poster's width in mm.
    #[arg(long, value_name = "MM")]
    pub width_mm: Option<f64>,
    /// Depth of the raised regions in mm.
    #[arg(long, value_name = "MM", conflicts_with = "depth_ratio")]
    pub depth_mm: Option<f64>,
    /// Depth of the raised regions as a fraction of the object's height (default 1/40 = 0.025).
    #[arg(long, value_name = "R")]
    pub depth_ratio: Option<f64>,
    /// Width of each insert's gluing flange beyond its hole, mm.
    #[arg(long, value_name = "MM", default_value_t = 5.0)]
    pub flange_mm: f64,
    /// Thickness of an insert under its deepest point, mm (default: the printer's plate).
    #[arg(long, value_name = "MM")]
    pub plate_mm: Option<f64>,
    /// Overlap between the sheets of a tiled poster, mm.
    #[arg(long, value_name = "MM", default_value_t = 10.0)]
    pub overlap_mm: f64,
    /// How the raised regions are made shallower.
    #[command(flatten)]
    pub compression: CompressionTuning,
}

impl FlatTuning {
    /// The flags' defaults with a paper and a printer (for commands that make a flat print on the side).
    pub fn with_profiles(paper: &str, printer: &str) -> FlatTuning {
        FlatTuning {
            paper: paper.into(),
            printer: printer.into(),
            height_mm: None,
            width_mm: None,
            depth_mm: None,
            depth_ratio: None,
            flange_mm: 5.0,
            plate_mm: None,
            overlap_mm: 10.0,
            compression: CompressionTuning::default(),
        }
    }
}

/// `hollowface papercraft`.
#[derive(Debug, Args)]
pub struct PapercraftArgs {
    /// A relief folder written by `hollowface relief`, or a mesh (OBJ or STL).
    #[arg(value_name = "RELIEF_DIR|MESH")]
    pub input: PathBuf,
    /// The output folder.
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    /// Papercraft options.
    #[command(flatten)]
    pub tuning: PapercraftTuning,
}

/// Options of the papercraft nets.
#[derive(Debug, Args)]
pub struct PapercraftTuning {
    /// The paper: a shipped paper profile's id (a4, letter, a3) or a .toml file.
    #[arg(long, value_name = "NAME|FILE", default_value = "a4")]
    pub paper: String,
    /// Simplify to at most this many faces (default: 500 for a relief; a mesh finer than its print size allows, as many faces of --min-feature-mm features as its surface holds, 100 to 2000, with a note). The simplification then removes edges and faces below --min-feature-mm, so fewer faces may be left.
    #[arg(long, value_name = "N")]
    pub faces: Option<usize>,
    /// Simplify as far as the surface moves by at most this many mm: a bound on the sampled symmetric Hausdorff distance the report gives (with or instead of --faces).
    #[arg(long, value_name = "MM")]
    pub max_error_mm: Option<f64>,
    /// The model's longest side in mm (default: a relief 150 mm; a mesh keeps its units as mm).
    #[arg(long, value_name = "MM")]
    pub size_mm: Option<f64>,
    /// Height of the glue tabs in mm.
    #[arg(long, value_name = "MM", default_value_t = 5.0)]
    pub tab_mm: f64,
    /// Folds flatter than this many degrees are not drawn.
    #[arg(long, value_name = "DEG", default_value_t = 1.0)]
    pub fold_threshold_deg: f64,
    /// Height of the edge numbers in mm: each is printed on its glue tab or inside its face beside the edge,
    /// at this size where there is room (never smaller unless no place on the face holds it; the report
    /// counts those).
    #[arg(long, value_name = "MM", default_value_t = 2.0)]
    pub label_mm: f64,
    /// The smallest face altitude and edge at print size, in mm: a simplification (--faces, --max-error-mm or the automatic budget) collapses shorter edges and flips or collapses thinner faces, and the automatic budget counts faces of this size; a mesh kept as given is only measured (0: no minimum).
    #[arg(long, value_name = "MM", default_value_t = hollowface::papercraft::MIN_FEATURE_MM)]
    pub min_feature_mm: f64,
    /// Add Silhouette-style registration marks (a 5 mm square top left, 20 mm L marks top right and bottom
    /// left, 10 mm from the edges) and keep their corners free: margins of at least 32 mm.
    #[arg(long)]
    pub print_and_cut: bool,
}

/// `hollowface face-space`.
#[derive(Debug, Args)]
pub struct FaceSpaceArgs {
    /// The face space: an eos/Surrey `.bin` model or a hollowface face-space file.
    #[arg(value_name = "MODEL")]
    pub input: PathBuf,
    /// Expression blendshapes (eos `.bin`) to keep with it.
    #[arg(long, value_name = "FILE")]
    pub blendshapes: Option<PathBuf>,
    /// Write the face space here: eos format for a `.bin` name, hollowface's own format otherwise (`.hfs`).
    #[arg(short, long, value_name = "OUT")]
    pub output: Option<PathBuf>,
    /// Write a face of the space as OBJ: the mean, plus --coefficient and --expression.
    #[arg(long, value_name = "FACE.obj")]
    pub obj: Option<PathBuf>,
    /// A shape coefficient in standard deviations, K=VALUE (K from 0); repeat for several.
    #[arg(long = "coefficient", value_name = "K=VALUE", allow_hyphen_values = true)]
    pub coefficients: Vec<String>,
    /// An expression by name (or index) and weight, NAME=WEIGHT (1 = the full expression); repeat for several.
    #[arg(long = "expression", value_name = "NAME=WEIGHT", allow_hyphen_values = true)]
    pub expressions: Vec<String>,
}

/// `hollowface portrait`.
#[derive(Debug, Args)]
pub struct PortraitArgs {
    /// The picture (JPEG or PNG).
    #[arg(value_name = "IMAGE")]
    pub image: PathBuf,
    /// Its 68 iBUG face landmarks: a `.pts` file (x y in pixels) or a JSON list of [x, y].
    #[arg(long, value_name = "FILE.pts")]
    pub landmarks: PathBuf,
    /// The face space (eos/Surrey `.bin` or hollowface's own format).
    #[arg(long, value_name = "FILE")]
    pub face_space: PathBuf,
    /// Its expression blendshapes (eos `.bin`): needed for --smile and --expression.
    #[arg(long, value_name = "FILE")]
    pub blendshapes: Option<PathBuf>,
    /// The face space's iBUG-68 landmark map (eos' `ibug_to_sfm.txt` for the Surrey model).
    #[arg(long, value_name = "FILE")]
    pub landmark_map: PathBuf,
    /// The face space's outline vertices for the jaw landmarks (eos' `sfm_model_contours.json`).
    #[arg(long, value_name = "FILE")]
    pub contours: Option<PathBuf>,
    /// The smile that comes and goes: poses with the `happiness` and the `sadness` expressions added (the default when no other pose is asked for).
    #[arg(long)]
    pub smile: bool,
    /// A pose with another expression, NAME=WEIGHT (e.g. sadness=1); repeat for several.
    #[arg(long = "expression", value_name = "NAME=WEIGHT")]
    pub expressions: Vec<String>,
    /// Eyes that follow you: two poses with the eyes turned left and right about their centres.
    #[arg(long)]
    pub eyes: bool,
    /// How far the eyes turn in those poses, degrees.
    #[arg(long, value_name = "DEG", default_value_t = 15.0)]
    pub eye_angle: f64,
    /// The face prior's pull (eq. 7; 0 turns it off).
    #[arg(long, default_value_t = hollowface::face::DeformOptions::DEFAULT_ALPHA)]
    pub alpha: f64,
    /// Grid cells along the picture's longer side.
    #[arg(long, default_value_t = hollowface::heightfield::RasterOptions::DEFAULT_RESOLUTION)]
    pub resolution: usize,
    /// The surface the painting's relief is made for (its size and depth ratio).
    #[arg(long, value_name = "NAME|FILE", default_value = "canvas-oil")]
    pub canvas: String,
    /// The paper of the flat print (with --eyes: a poster with only the eyes raised).
    #[arg(long, value_name = "NAME|FILE", default_value = "a4")]
    pub paper: String,
    /// The printer of the flat print's inserts.
    #[arg(long, value_name = "NAME|FILE", default_value = "prusa-mk4")]
    pub printer: String,
    /// The output folder.
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
}

/// `hollowface profiles`.
#[derive(Debug, Args)]
pub struct ProfilesArgs {
    /// Validate this profile file instead of listing the shipped ones.
    #[arg(long, value_name = "FILE.toml")]
    pub check: Option<PathBuf>,
}

/// `hollowface demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// The output folder.
    #[arg(short, long, value_name = "DIR", default_value = "hollowface-demo")]
    pub output: PathBuf,
    /// Relief options.
    #[command(flatten)]
    pub tuning: ReliefTuning,
    /// Preview options.
    #[command(flatten)]
    pub preview: PreviewTuning,
}
