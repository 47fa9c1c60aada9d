//! One benchmark per stage on fixed inputs, plus the whole command (`cargo bench`).
//!
//! A plain harness on stable: each case runs a few times and the best and median wall times are printed.
//! Figures quoted in the README come from here, with the machine they were measured on.

use hollowface::heightfield::{RasterOptions, rasterize};
use hollowface::io::gif::encode_gif;
use hollowface::math::{Vec3, rotation, smoothstep};
use hollowface::mesh::{Animation, Mesh, MeshParts, Pose};
use hollowface::preview::{PreviewOptions, preview_relief};
use hollowface::relief::{ReliefOptions, make_relief};
use hollowface::render::{Camera, RenderMesh, RenderOptions, render};
use hollowface::solver::{PoissonOptions, PoissonSolver, apply_operator};
use hollowface::weights::{WeightsOptions, solve_weights};
use std::time::{Duration, Instant};

#[path = "../tests/integration/gltf_writer.rs"]
#[allow(dead_code)]
mod gltf_writer;

/// Runs `f` `runs` times and prints the best and median times.
fn bench<T>(name: &str, runs: usize, mut f: impl FnMut() -> T) -> Duration {
    let mut times = Vec::with_capacity(runs);
    for _ in 0..runs {
        let t = Instant::now();
        std::hint::black_box(f());
        times.push(t.elapsed());
    }
    times.sort();
    let best = times[0];
    println!(
        "{name:<48} best {:>9.4} s   median {:>9.4} s   ({runs} runs)",
        best.as_secs_f64(),
        times[runs / 2].as_secs_f64()
    );
    best
}

/// A 224 × 224 grid sheet (50,176 vertices) whose right half turns about the vertical axis through its middle
/// (a smooth band between) and whose top-right corner also flaps about its own axis: three poses.
fn sheet_animation(two_parts: bool) -> Animation {
    let n = 224;
    let mut positions = Vec::with_capacity(n * n);
    for j in 0..n {
        for i in 0..n {
            let (x, y) = (i as f64 / 22.4 - 5.0, j as f64 / 22.4 - 5.0);
            positions.push(Vec3::new(x, y, 0.3 * (x * 0.7).sin() * (y * 0.5).cos()));
        }
    }
    let mut triangles = Vec::with_capacity(2 * (n - 1) * (n - 1));
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            let k = (j * n + i) as u32;
            triangles.push([k, k + 1, k + n as u32]);
            triangles.push([k + 1, k + n as u32 + 1, k + n as u32]);
        }
    }
    let rest = Mesh::new(MeshParts { positions: positions.clone(), triangles, ..MeshParts::default() })
        .expect("sheet");
    let poses = [10.0f64, 20.0, 30.0]
        .iter()
        .map(|&a| {
            let turn = rotation(Vec3::y(), a.to_radians());
            let flap = rotation(Vec3::x(), (a * 1.5).to_radians());
            let corner = Vec3::new(3.0, 3.0, 0.0);
            let moved = positions
                .iter()
                .map(|v| {
                    let c =
                        if two_parts { smoothstep(2.8, 3.2, v.y) * smoothstep(2.8, 3.2, v.x) } else { 0.0 };
                    let q = v + (flap * (v - corner) + corner - v) * c;
                    q + (turn * q - q) * smoothstep(-1.0, 1.0, v.x)
                })
                .collect();
            Pose { name: format!("{a}°"), positions: moved }
        })
        .collect();
    Animation::new(rest, poses).expect("poses")
}

/// The weights of a 50k-vertex mesh with 3 poses: one rigid motion, and two parts.
fn weights_50k() {
    println!("== weights of a 50,176-vertex sheet, 3 poses");
    for (name, two_parts) in [("weights 50k, one part", false), ("weights 50k, two parts", true)] {
        let animation = sheet_animation(two_parts);
        let w = solve_weights(&animation, &WeightsOptions::default()).expect("weights");
        println!(
            "{name}: {} part(s), relative residual {:.2e}, {} rounds",
            w.report.parts.len(),
            w.report.relative_residual,
            w.report.iterations
        );
        bench(name, 3, || solve_weights(&animation, &WeightsOptions::default()).expect("weights"));
    }
}

/// The masked Poisson benchmark grid: a filled ellipse covering about 60 % of an `n × n` square, and the
/// right-hand side `b = A h` of a smooth height field `h` that vanishes outside it.
fn ellipse_problem(n: usize) -> (Vec<bool>, Vec<f64>) {
    let mut mask = vec![false; n * n];
    let mut h = vec![0.0; n * n];
    let a = 0.874 * 0.5 * n as f64; // π a² = 0.6 n²
    for i in 0..n {
        for j in 0..n {
            let (x, y) =
                ((j as f64 + 0.5 - 0.5 * n as f64) / a, (i as f64 + 0.5 - 0.5 * n as f64) / (0.95 * a));
            let r2 = x * x + y * y;
            if r2 < 1.0 {
                mask[i * n + j] = true;
                h[i * n + j] = (1.0 - r2).powi(2) * (1.0 + 0.3 * (5.0 * x).sin() * (3.0 * y).cos());
            }
        }
    }
    let mut b = vec![0.0; n * n];
    apply_operator(n, n, &mask, None, &h, &mut b);
    (mask, b)
}

fn poisson() {
    println!("== masked Poisson solve (ellipse, ~60 % of the square), relative residual 1e-8, zero start");
    let options = PoissonOptions::default();
    let mut previous: Option<[Duration; 3]> = None;
    for n in [256, 512, 1024, 2048] {
        let (mask, b) = ellipse_problem(n);
        // The same ellipse one column to the right: another system of the same size.
        let mut shifted_mask = vec![false; n * n];
        let mut shifted_b = vec![0.0; n * n];
        for k in 0..n * n {
            if k % n + 1 < n {
                shifted_mask[k + 1] = mask[k];
                shifted_b[k + 1] = b[k];
            }
        }
        let mut x = vec![0.0; n * n];
        let mut solver = PoissonSolver::new();
        let report = solver.solve(n, n, &mask, None, &b, &mut x, &options).expect("solve");
        let runs = if n >= 2048 { 3 } else { 5 };
        // 1. A fresh solver each run: its buffers allocated and the multigrid set up, as a one-off caller
        //    (the relief command) pays them.
        let fresh = bench(
            &format!("poisson {n}² ({} unknowns, {} iterations)", report.unknown_count, report.iterations),
            runs,
            || {
                x.iter_mut().for_each(|v| *v = 0.0);
                PoissonSolver::new().solve(n, n, &mask, None, &b, &mut x, &options).expect("solve")
            },
        );
        // 2. A solver whose buffers exist, given another system each run: the set-up, no allocation (what
        //    each solve of the print command's β search pays).
        let mut flip = false;
        let warm = bench(&format!("poisson {n}², buffers reused, set-up each run"), runs, || {
            flip = !flip;
            let (m, rhs) = if flip { (&shifted_mask, &shifted_b) } else { (&mask, &b) };
            x.iter_mut().for_each(|v| *v = 0.0);
            solver.solve(n, n, m, None, rhs, &mut x, &options).expect("solve")
        });
        // 3. The same system again: neither allocation nor set-up.
        solver.solve(n, n, &mask, None, &b, &mut x, &options).expect("solve");
        let again = bench(&format!("poisson {n}², the same system again (no set-up)"), runs, || {
            x.iter_mut().for_each(|v| *v = 0.0);
            solver.solve(n, n, &mask, None, &b, &mut x, &options).expect("solve")
        });
        let now = [fresh, warm, again];
        if let Some(p) = previous {
            let ratio = |k: usize| now[k].as_secs_f64() / f64::max(1e-9, p[k].as_secs_f64());
            println!(
                "{:<48} {:.2}× / {:.2}× / {:.2}× the previous size's time (fresh / reused / again)",
                "",
                ratio(0),
                ratio(1),
                ratio(2)
            );
        }
        previous = Some(now);
    }
}

fn stages() {
    println!("== stages on the built-in bunny (1839 vertices, 3 poses)");
    let animation = hollowface::demo::bunny_animation().expect("bunny");
    bench("weights (parts, eq. 2 per part, smoothing)", 5, || {
        solve_weights(&animation, &WeightsOptions::default()).expect("weights")
    });
    let w = solve_weights(&animation, &WeightsOptions::default()).expect("weights").values;
    let options = RasterOptions::default();
    bench("rasterize 1024", 5, || rasterize(animation.rest(), &w, &options).expect("raster"));
    let (field, _, _) = rasterize(animation.rest(), &w, &options).expect("raster");
    // A fresh solver each run, as in the command (a reused one skips the set-up of the same system).
    bench("relief 1024 (gradients, λ, Poisson)", 5, || {
        make_relief(&field, &ReliefOptions::default(), &mut PoissonSolver::new()).expect("relief")
    });
    let (relief, _) =
        make_relief(&field, &ReliefOptions::default(), &mut PoissonSolver::new()).expect("relief");
    let mesh = RenderMesh::from_height_field(&relief.field);
    println!("== preview of the 1024 relief ({} triangles)", mesh.triangles.len());
    let (lo, hi) = mesh.bounds();
    let camera =
        Camera::orthographic((lo + hi) * 0.5, 0.54 * (hi.x - lo.x).max(hi.y - lo.y)).with_angles(20.0, 0.0);
    bench("render mesh from the height field", 5, || RenderMesh::from_height_field(&relief.field));
    bench("render one 512² frame (2×2 supersampling)", 5, || {
        render(&mesh, &camera, &RenderOptions::default())
    });
    let options = PreviewOptions::default();
    bench("default sweep (13 frames of 512²) + GIF", 3, || {
        let frames: Vec<_> = options
            .angles
            .iter()
            .map(|&a| render(&mesh, &camera.with_angles(a, 0.0), &RenderOptions::default()).image)
            .collect();
        encode_gif(&frames, 120, true).expect("gif")
    });
    bench("whole preview (sweep, contact sheet, poses)", 3, || {
        preview_relief(&relief, Some(&animation), &options).expect("preview")
    });
}

fn solid() {
    println!(
        "== adaptive solid (TIN top + walls + plate) on the shared height maps, error as a fraction of the depth"
    );
    let dir = shared_dir().join("relief");
    // fogleman/hmm with a base on this machine class (../shared/data/README.md).
    for (file, fraction, hmm) in [
        ("hm1024.png", 1e-3, "30,460 tri, 0.13 s"),
        ("hm2048.png", 1e-3, "41,568 tri, 0.69 s"),
        ("hm2048.png", 1e-4, "248,886 tri, 1.12 s"),
    ] {
        let Ok(bytes) = std::fs::read(dir.join(file)) else {
            println!("({file} is absent: skipped)");
            continue;
        };
        let image = hollowface::io::image::decode_grey(&bytes).expect("png");
        let relief = hollowface::print::height_map_relief(
            &image.samples,
            image.width,
            image.height,
            65535.0,
            10.0,
            0.1,
        )
        .expect("relief");
        let (lo, hi) = relief.field.height_range();
        let options = hollowface::solid::SolidOptions::new(fraction * (hi - lo), 2.0);
        let (_, report) = hollowface::solid::build_solid(&relief.field, &options).expect("solid");
        bench(
            &format!(
                "{file} at {fraction}: {} triangles, error {:.1e} (hmm: {hmm})",
                report.triangle_count,
                report.max_top_error / (hi - lo)
            ),
            3,
            || hollowface::solid::build_solid(&relief.field, &options).expect("solid"),
        );
        if let Some(hmm) = std::env::var_os("HOLLOWFACE_HMM") {
            run_hmm(std::path::Path::new(&hmm), &dir.join(file), fraction);
        }
    }
}

/// Runs a local build of fogleman/hmm (`$HOLLOWFACE_HMM`) on the same height map, best of 3, and prints its
/// triangle count and its own timings of the triangulation and the base (loading and writing left out),
/// so that the two meshers are compared in the same minute on this machine, whose speed drifts.
fn run_hmm(hmm: &std::path::Path, png: &std::path::Path, fraction: f64) {
    let out = std::env::temp_dir().join(format!("hollowface-bench-hmm-{}.stl", std::process::id()));
    let mut best: Option<(f64, String)> = None;
    for _ in 0..3 {
        let run = std::process::Command::new(hmm)
            .arg(png)
            .arg(&out)
            .args(["-z", "10", "-e", &fraction.to_string(), "-b", "2"])
            .output();
        let Ok(run) = run.map(|o| String::from_utf8_lossy(&o.stdout).into_owned()) else {
            println!("({} did not run: skipped)", hmm.display());
            return;
        };
        // Lines such as `triangulating... 1.27s`, `adding solid base... 0.04s` and `  triangles = 248886`.
        let seconds = |label: &str| {
            run.lines()
                .find(|l| l.starts_with(label))
                .and_then(|l| l.rsplit(' ').next())
                .and_then(|t| t.trim_end_matches('s').parse::<f64>().ok())
        };
        let triangles = run.lines().find_map(|l| l.trim().strip_prefix("triangles = ")).unwrap_or("?");
        if let (Some(t), Some(b)) = (seconds("triangulating"), seconds("adding solid base"))
            && best.as_ref().is_none_or(|(s, _)| t + b < *s)
        {
            best = Some((t + b, triangles.to_string()));
        }
    }
    let _ = std::fs::remove_file(&out);
    match best {
        Some((s, n)) => {
            println!("  hmm here and now: {n} triangles, triangulation and base best {s:.4} s (3 runs)")
        }
        None => println!("({} printed no timings: skipped)", hmm.display()),
    }
}

/// The shared test data: `$HOLLOWFACE_SHARED_DATA` when set (as for the tests), else `../shared/data` beside
/// the repository.
fn shared_dir() -> std::path::PathBuf {
    std::env::var_os("HOLLOWFACE_SHARED_DATA")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data"))
}

fn shared(relative: &str) -> Option<std::path::PathBuf> {
    let p = shared_dir().join(relative);
    if p.exists() {
        Some(p)
    } else {
        println!("({relative} is absent: skipped)");
        None
    }
}

fn papercraft() {
    use hollowface::papercraft::{PapercraftOptions, TextureMapping, make_papercraft};
    println!("== papercraft: simplification, unfolding on A4 (5 mm margins, 5 mm tabs)");
    // The simplification benchmark of issue 5: the full grid of hm1024 (1024² samples over a unit square,
    // height 5 % of the width) to 20,931 faces; meshoptimizer 0.2.30 takes 2.45 s here at 0.027 %.
    if let Some(path) = shared("relief/hm1024.png") {
        let image = hollowface::io::image::decode_grey(&std::fs::read(path).expect("read")).expect("png");
        let (w, h) = (image.width, image.height);
        let positions: Vec<[f64; 3]> = (0..h)
            .flat_map(|i| (0..w).map(move |j| (i, j)))
            .map(|(i, j)| {
                let z = image.samples[i * w + j] as f64 / 65535.0 * 0.05;
                [j as f64 / (w - 1) as f64, 1.0 - i as f64 / (h - 1) as f64, z]
            })
            .collect();
        let mut triangles = Vec::with_capacity(2 * (w - 1) * (h - 1));
        for i in 0..h - 1 {
            for j in 0..w - 1 {
                let a = (i * w + j) as u32;
                let (b, c, d) = (a + 1, a + w as u32, a + w as u32 + 1);
                triangles.push([a, c, b]);
                triangles.push([b, c, d]);
            }
        }
        let options = hollowface::simplify::SimplifyOptions {
            target_faces: Some(20_931),
            ..hollowface::simplify::SimplifyOptions::default()
        };
        let (p, t, _) = hollowface::simplify::simplify(&positions, &triangles, &options).expect("simplify");
        let hd = hollowface::simplify::hausdorff((&positions, &triangles), (&p, &t), 2_000_000);
        let diagonal = (1.0f64 + 1.0 + 0.05f64.powi(2)).sqrt();
        bench(
            &format!(
                "simplify hm1024 {} → {} faces, Hausdorff {:.4} % of the diagonal (meshoptimizer: 2.45 s, 0.027 %)",
                triangles.len(),
                t.len(),
                100.0 * hd.symmetric / diagonal
            ),
            3,
            || hollowface::simplify::simplify(&positions, &triangles, &options).expect("simplify"),
        );
    }
    let mut options = PapercraftOptions::new([210.0, 297.0], 5.0);
    for (file, size) in [
        ("papercraft/bunny500_mm.obj", None),
        ("papercraft/icosphere2_r50mm.obj", None),
        ("papercraft/icosphere3_r50mm.obj", None),
        ("bunny/bunny.obj", Some(100.0)),
    ] {
        let Some(path) = shared(file) else { continue };
        let (mesh, _) = hollowface::io::obj::load_obj(&path).expect("obj");
        let positions: Vec<[f64; 3]> = mesh.positions().iter().map(|v| [v.x, v.y, v.z]).collect();
        options.size_mm = size;
        let run =
            || make_papercraft(&positions, mesh.triangles(), &TextureMapping::None, &options).expect("net");
        let r = run().report.net;
        bench(
            &format!(
                "{file}: {} pieces, {} pages, {} tabs, {} marks, {} overlaps, paper use {:.2}",
                r.pieces, r.pages, r.tabs, r.marks, r.overlaps, r.paper_use
            ),
            3,
            run,
        );
    }
    papercraft_100k();
}

/// A 100,000-face bumpy torus, 100 mm across, with no face budget: the automatic buildable budget.
fn papercraft_100k() {
    use hollowface::papercraft::{PapercraftOptions, TextureMapping, make_papercraft};
    let (nu, nv) = (250u32, 200u32);
    let mut positions = Vec::new();
    for i in 0..nu {
        let u = std::f64::consts::TAU * i as f64 / nu as f64;
        for j in 0..nv {
            let v = std::f64::consts::TAU * j as f64 / nv as f64;
            let r = 15.0 * (1.0 + 0.08 * (7.0 * u).sin() * (5.0 * v).sin());
            positions.push([(35.0 + r * v.cos()) * u.cos(), (35.0 + r * v.cos()) * u.sin(), r * v.sin()]);
        }
    }
    let at = |i: u32, j: u32| (i % nu) * nv + j % nv;
    let triangles: Vec<[u32; 3]> = (0..nu)
        .flat_map(|i| (0..nv).map(move |j| (i, j)))
        .flat_map(|(i, j)| {
            [[at(i, j), at(i + 1, j), at(i + 1, j + 1)], [at(i, j), at(i + 1, j + 1), at(i, j + 1)]]
        })
        .collect();
    let mut options = PapercraftOptions::new([210.0, 297.0], 5.0);
    options.auto_faces = true;
    let run = || make_papercraft(&positions, &triangles, &TextureMapping::None, &options).expect("net");
    let r = run().report;
    bench(
        &format!(
            "torus of {} faces, no budget: {:?} automatic faces, Hausdorff {:.3} mm, {} pieces, {} overlaps",
            triangles.len(),
            r.auto_faces,
            r.hausdorff.as_ref().map_or(0.0, |h| h.symmetric),
            r.net.pieces,
            r.net.overlaps
        ),
        1,
        run,
    );
}

fn face_prior() {
    use hollowface::face::{Alignment, FacePrior};
    println!(
        "== face prior on the Surrey smile example (the model's mean, mean + happiness, mean + sadness), 1024"
    );
    let Some(dir) = shared("sfm/sfm_shape_3448.bin").and_then(|p| p.parent().map(|d| d.to_path_buf())) else {
        return;
    };
    let fs = hollowface::io::face_space::load_face_space(
        &dir.join("sfm_shape_3448.bin"),
        Some(&dir.join("expression_blendshapes_3448.bin")),
    )
    .expect("face space");
    let Some(hollowface::face::Expression::Blendshapes(shapes)) = &fs.expression else { return };
    let vec3 = |v: Vec<[f64; 3]>| {
        v.into_iter().map(|p| hollowface::math::Vec3::new(p[0], p[1], p[2])).collect::<Vec<_>>()
    };
    let rest = hollowface::mesh::Mesh::new(hollowface::mesh::MeshParts {
        positions: vec3(fs.instance(&[], &[]).expect("mean")),
        triangles: fs.triangles.clone(),
        ..Default::default()
    })
    .expect("mesh");
    let poses = ["happiness", "sadness"]
        .iter()
        .map(|n| {
            let beta: Vec<f64> = shapes.iter().map(|s| if s.name == *n { 1.0 } else { 0.0 }).collect();
            hollowface::mesh::Pose {
                name: n.to_string(),
                positions: vec3(fs.instance(&[], &beta).expect("pose")),
            }
        })
        .collect();
    let animation = hollowface::mesh::Animation::new(rest.clone(), poses).expect("animation");
    let w = solve_weights(&animation, &WeightsOptions::default()).expect("weights").values;
    let (field, raster, _) = rasterize(&rest, &w, &RasterOptions::default()).expect("raster");
    // A fresh solver each run, as in the command: a reused one would skip the multigrid set-up of the same
    // system from the second run on.
    let plain = ReliefOptions::default();
    let base = bench("relief 1024 without the prior", 5, || {
        make_relief(&field, &plain, &mut PoissonSolver::new()).expect("relief")
    });
    let placed = rest.positions().iter().map(|p| [p.x, p.y, p.z - raster.base_z]).collect();
    let mut with = ReliefOptions::default();
    with.prior = Some(FacePrior::new(fs.clone(), 0.2, Alignment::Correspondence(placed)));
    let prior = bench("relief 1024 with the prior (α = 0.2)", 5, || {
        make_relief(&field, &with, &mut PoissonSolver::new()).expect("relief")
    });
    println!(
        "the prior adds {:.0} % to the relief stage",
        100.0 * (prior.as_secs_f64() / base.as_secs_f64() - 1.0)
    );
    whole_relief_with_prior(&dir);
}

/// The whole `relief` command on the Surrey smile example, as the README makes it (the example's files are
/// written to a temporary folder and removed: nothing derived from the model is kept), without and with the
/// prior in alternating pairs, since this machine's speed drifts within minutes.
fn whole_relief_with_prior(sfm: &std::path::Path) {
    let exe = env!("CARGO_BIN_EXE_hollowface");
    let dir = std::env::temp_dir().join(format!("hollowface-bench-face-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temporary folder");
    let path = |n: &str| dir.join(n).display().to_string();
    let run = |args: &[String]| {
        let status = std::process::Command::new(exe).args(args).status().expect("run");
        assert!(status.success(), "{args:?}");
    };
    let strings = |a: &[&str]| a.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    run(&strings(&[
        "face-space",
        &sfm.join("sfm_shape_3448.bin").display().to_string(),
        "--blendshapes",
        &sfm.join("expression_blendshapes_3448.bin").display().to_string(),
        "-q",
        "-o",
        &path("sfm.hfs"),
    ]));
    run(&strings(&["face-space", &path("sfm.hfs"), "-q", "--obj", &path("mean.obj")]));
    for (pose, file) in [("happiness=1", "smile.obj"), ("sadness=1", "sad.obj")] {
        run(&strings(&["face-space", &path("sfm.hfs"), "-q", "--expression", pose, "--obj", &path(file)]));
    }
    let relief = |prior: bool| {
        let mut args = strings(&[
            "relief",
            "--mesh",
            &path("mean.obj"),
            "--pose",
            &path("smile.obj"),
            "--pose",
            &path("sad.obj"),
            "-q",
            "-o",
            &path(if prior { "with" } else { "without" }),
        ]);
        if prior {
            args.extend(strings(&["--face-space", &path("sfm.hfs")]));
        }
        let t = Instant::now();
        run(&args);
        t.elapsed().as_secs_f64()
    };
    let pairs = 8;
    let (mut plain, mut with, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..pairs {
        let (a, b) = (relief(false), relief(true));
        plain.push(a);
        with.push(b);
        ratios.push(b / a - 1.0);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (best_plain, best_with) = (
        plain.iter().copied().fold(f64::INFINITY, f64::min),
        with.iter().copied().fold(f64::INFINITY, f64::min),
    );
    println!(
        "relief command, Surrey smile, 1024, {pairs} alternating pairs: without the prior best {best_plain:.3} s median {:.3} s, with it best {best_with:.3} s median {:.3} s; the prior adds {:.0} % (best runs), {:.0} % (median of the pairs)",
        median(&mut plain),
        median(&mut with),
        100.0 * (best_with / best_plain - 1.0),
        100.0 * median(&mut ratios)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn whole_command() {
    println!("== the whole command (the built binary, writing every output)");
    let dir = std::env::temp_dir().join(format!("hollowface-bench-{}", std::process::id()));
    let exe = env!("CARGO_BIN_EXE_hollowface");
    let shared = shared_dir().join("bunny");
    if shared.join("bunny.obj").is_file() {
        let arg = |n: &str| shared.join(n).display().to_string();
        let args = [
            "relief".to_string(),
            "--mesh".into(),
            arg("bunny.obj"),
            "--pose".into(),
            arg("head_turn_1.obj"),
            "--pose".into(),
            arg("head_turn_2.obj"),
            "--pose".into(),
            arg("head_turn_3.obj"),
            "-q".into(),
            "-o".into(),
            dir.join("fixture").display().to_string(),
        ];
        bench("relief command, bunny fixture, 1024", 5, || {
            let status = std::process::Command::new(exe).args(&args).status().expect("run");
            assert!(status.success());
        });
    } else {
        println!("(the shared bunny fixture is absent: timing the built-in demo instead)");
    }
    let out = dir.join("demo").display().to_string();
    let relief_dir = dir.join("relief-for-print");
    let status = std::process::Command::new(exe)
        .args(["demo", "-q", "-o", &relief_dir.display().to_string()])
        .status()
        .expect("run");
    assert!(status.success());
    let stl = dir.join("bunny.stl").display().to_string();
    bench("print command, bunny 1024 relief, Prusa MK4, 120 mm", 3, || {
        let status = std::process::Command::new(exe)
            .args([
                "print",
                &relief_dir.display().to_string(),
                "--profile",
                "prusa-mk4",
                "--height-mm",
                "120",
                "-q",
                "-o",
                &stl,
            ])
            .status()
            .expect("run");
        assert!(status.success());
    });
    bench("demo command (built-in bunny), 1024", 5, || {
        let status = std::process::Command::new(exe).args(["demo", "-q", "-o", &out]).status().expect("run");
        assert!(status.success());
    });
    let _ = std::fs::remove_dir_all(&dir);
}

fn main() {
    // `cargo bench -- poisson` runs one group; no argument runs all.
    let filter: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with("--")).collect();
    let wanted = |name: &str| filter.is_empty() || filter.iter().any(|f| name.contains(f.as_str()));
    if wanted("poisson") {
        poisson();
    }
    if wanted("stages") {
        stages();
    }
    if wanted("weights") {
        weights_50k();
    }
    if wanted("solid") {
        solid();
    }
    if wanted("papercraft") {
        papercraft();
    }
    if wanted("face") {
        face_prior();
    }
    if wanted("command") {
        whole_command();
    }
    if wanted("gltf") {
        gltf_clip();
    }
}

/// A skinned grid of 224 × 224 vertices (50,176; 99,458 triangles) facing +Z, four joints in a chain up
/// the grid, each vertex weighted between its two nearest joints, and a one-second clip of 30 keys turning
/// every joint: the `.glb` decoded and the clip evaluated at 30 poses.
fn gltf_clip() {
    println!("== glTF clip: a 50k-vertex skinned mesh, 30 poses");
    let n = 224;
    let mut w = gltf_writer::GltfWriter::default();
    let mut positions = Vec::new();
    let (mut joints, mut weights) = (Vec::new(), Vec::new());
    for k in 0..n * n {
        let (x, y) = ((k % n) as f32 / (n - 1) as f32, (k / n) as f32 / (n - 1) as f32);
        positions.extend([x - 0.5, 3.0 * y, 0.2 * (6.0 * x).sin()]);
        let s = (3.0 * y).min(2.999);
        let j = s.floor();
        joints.extend([j as u16, (j as u16 + 1).min(3), 0, 0]);
        weights.extend([1.0 - (s - j), s - j, 0.0, 0.0]);
    }
    let mut indices = Vec::new();
    for i in 0..n - 1 {
        for j in 0..n - 1 {
            let k = (i * n + j) as u32;
            indices.extend([k, k + 1, k + n as u32 + 1, k, k + n as u32 + 1, k + n as u32]);
        }
    }
    let pos = w.floats(&positions, "VEC3");
    let ind = w.indices(&indices);
    let joints = w.u16s(&joints, "VEC4");
    let weights = w.floats(&weights, "VEC4");
    let mut ibm = Vec::new();
    for j in 0..4 {
        ibm.extend([1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, -(j as f32), 0.0, 1.0]);
    }
    let ibm = w.floats(&ibm, "MAT4");
    let times: Vec<f32> = (0..30).map(|k| k as f32 / 29.0).collect();
    let input = w.floats(&times, "SCALAR");
    let keys: Vec<f32> = times
        .iter()
        .flat_map(|t| {
            let a = 0.3 * (6.0 * t).sin();
            [0.0, 0.0, a.sin(), a.cos()]
        })
        .collect();
    let output = w.floats(&keys, "VEC4");
    let doc = serde_json::json!({
        "scenes": [{ "nodes": [0, 4] }],
        "nodes": [
            { "children": [1] }, { "translation": [0.0, 1.0, 0.0], "children": [2] },
            { "translation": [0.0, 1.0, 0.0], "children": [3] }, { "translation": [0.0, 1.0, 0.0] },
            { "mesh": 0, "skin": 0 },
        ],
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": pos, "JOINTS_0": joints, "WEIGHTS_0": weights }, "indices": ind }] }],
        "skins": [{ "joints": [0, 1, 2, 3], "inverseBindMatrices": ibm }],
        "animations": [{
            "samplers": [{ "input": input, "output": output, "interpolation": "LINEAR" }],
            "channels": (1..4).map(|j| serde_json::json!({ "sampler": 0, "target": { "node": j, "path": "rotation" } })).collect::<Vec<_>>(),
        }],
    });
    let glb = w.glb(doc);
    let none = |_: &str| -> std::io::Result<Vec<u8>> { Err(std::io::ErrorKind::NotFound.into()) };
    let decode = || hollowface::io::gltf::decode_gltf(&glb, "bench.glb", &none).expect("glb").0;
    bench(&format!("decode the .glb ({} MB)", glb.len() >> 20), 5, decode);
    let scene = decode();
    let clip = &scene.rig.clips[0];
    bench("evaluate 30 poses", 5, || {
        times.iter().map(|&t| scene.rig.evaluate(Some(clip), t as f64)).collect::<Vec<_>>()
    });
    let rest = scene.rig.evaluate(None, 0.0);
    let poses: Vec<_> = times.iter().map(|&t| scene.rig.evaluate(Some(clip), t as f64)).collect();
    bench("choose 3 of the 30 poses (farthest-point sampling)", 5, || {
        hollowface::animation::choose_poses(&rest, &poses, 3)
    });
    bench("decode + rest mesh + 30 poses", 5, || {
        let scene = decode();
        let rest = scene.mesh(scene.rig.evaluate(None, 0.0)).expect("mesh");
        let poses: Vec<_> =
            times.iter().map(|&t| scene.rig.evaluate(Some(&scene.rig.clips[0]), t as f64)).collect();
        (rest, poses)
    });
}
