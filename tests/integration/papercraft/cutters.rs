//! The files for cutting machines, read back independently: each page's DXF parsed here as group code /
//! value pairs and matched to the SVG's cut and score layers; `--print-and-cut`'s registration marks where
//! the Silhouette standard puts them (in the SVG, and in the PDF rendered by poppler), with no piece and no
//! footer in their corners.

use crate::util::{TempDir, hollowface};

/// An L-shaped prism (two by two units with a one by one notch, one unit high): its inner corner folds
/// the other way from the outer ones.
const L_PRISM: &str = "v 0 0 0\nv 2 0 0\nv 2 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\n\
                       v 0 0 1\nv 2 0 1\nv 2 1 1\nv 1 1 1\nv 1 2 1\nv 0 2 1\n\
                       f 6 5 4 3 2 1\nf 7 8 9 10 11 12\n\
                       f 1 2 8 7\nf 2 3 9 8\nf 3 4 10 9\nf 4 5 11 10\nf 5 6 12 11\nf 6 1 7 12\n";

/// A cube: its square pieces reach into the page's corners.
const CUBE: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
                    f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";

use super::common::{Segment, svg_segments};

/// Runs the papercraft of `mesh` (OBJ text) on letter paper at `size` mm into `nets/`; returns the page count.
fn papercraft(tmp: &TempDir, mesh: &str, size: &str, extra: &[&str]) -> usize {
    std::fs::write(tmp.join("l.obj"), mesh).unwrap();
    let mut args = vec!["papercraft", "l.obj", "--paper", "letter", "--size-mm", size, "-o", "nets"];
    args.extend_from_slice(extra);
    let out = hollowface(tmp.path(), &args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let files = tmp.files();
    files.iter().filter(|f| f.starts_with("nets/page-") && f.ends_with(".svg")).count()
}

/// The DXF's (group code, value) pairs.
fn dxf_pairs(text: &str) -> Vec<(i32, String)> {
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len() % 2, 0, "a DXF is code / value pairs");
    lines.chunks(2).map(|p| (p[0].trim().parse().expect("a group code"), p[1].trim().to_string())).collect()
}

/// What a DXF page holds: header variables (name → value), layer names, closed polylines and lines by layer,
/// with y turned back down (page height `h`).
#[derive(Default)]
struct DxfPage {
    header: Vec<(String, String)>,
    layers: Vec<String>,
    polylines: Vec<(String, Vec<[f64; 2]>, bool)>,
    lines: Vec<(String, Segment)>,
}

fn parse_dxf(text: &str, h: f64) -> DxfPage {
    let pairs = dxf_pairs(text);
    assert_eq!(pairs.last(), Some(&(0, "EOF".to_string())));
    let mut page = DxfPage::default();
    // The entities: each starts at a code 0 and holds the pairs up to the next one.
    let mut entities: Vec<(String, Vec<(i32, String)>)> = Vec::new();
    for (code, value) in pairs {
        if code == 0 {
            entities.push((value, Vec::new()));
        } else if let Some(e) = entities.last_mut() {
            e.1.push((code, value));
        }
    }
    let get = |e: &[(i32, String)], code: i32| e.iter().find(|p| p.0 == code).map(|p| p.1.clone());
    let num = |e: &[(i32, String)], code: i32| get(e, code).unwrap().parse::<f64>().unwrap();
    let mut open: Option<(String, Vec<[f64; 2]>, bool)> = None;
    for (kind, e) in &entities {
        match kind.as_str() {
            "SECTION" if get(e, 2).as_deref() == Some("HEADER") => {
                for w in e.windows(2).filter(|w| w[0].0 == 9) {
                    page.header.push((w[0].1.clone(), w[1].1.clone()));
                }
            }
            "LAYER" => page.layers.push(get(e, 2).unwrap()),
            "LINE" => {
                let (a, b) = ([num(e, 10), h - num(e, 20)], [num(e, 11), h - num(e, 21)]);
                page.lines.push((get(e, 8).unwrap(), (a, b)));
            }
            "POLYLINE" => {
                let closed = get(e, 70).is_some_and(|f| f.parse::<i32>().unwrap() & 1 == 1);
                open = Some((get(e, 8).unwrap(), Vec::new(), closed));
            }
            "VERTEX" => open.as_mut().expect("a vertex in a polyline").1.push([num(e, 10), h - num(e, 20)]),
            "SEQEND" => page.polylines.push(open.take().expect("a polyline to end")),
            _ => {}
        }
    }
    page
}

fn same(s: Segment, t: Segment) -> bool {
    let close = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() < 1e-3 && (a[1] - b[1]).abs() < 1e-3;
    (close(s.0, t.0) && close(s.1, t.1)) || (close(s.0, t.1) && close(s.1, t.0))
}

#[test]
fn every_page_has_a_dxf_in_mm_with_the_svg_cut_and_score_lines_on_their_layers() {
    let tmp = TempDir::new("papercraft-dxf");
    let pages = papercraft(&tmp, L_PRISM, "90", &[]);
    assert!(pages >= 1);
    let [w, h] = [215.9, 279.4];
    let (mut cuts, mut scores) = (0, 0);
    for page in 1..=pages {
        let svg = std::fs::read_to_string(tmp.join(&format!("nets/page-{page:02}.svg"))).unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap();
        let dxf =
            parse_dxf(&std::fs::read_to_string(tmp.join(&format!("nets/page-{page:02}.dxf"))).unwrap(), h);
        let var = |name: &str| dxf.header.iter().find(|v| v.0 == name).map(|v| v.1.as_str());
        assert_eq!(var("$ACADVER"), Some("AC1009"), "R12, the version every cutter reads");
        assert_eq!(var("$INSUNITS"), Some("4"), "millimetres");
        for layer in ["CUT", "SCORE_MOUNTAIN", "SCORE_VALLEY", "SCORE_TAB"] {
            assert!(dxf.layers.iter().any(|l| l == layer), "layer {layer} in {:?}", dxf.layers);
        }
        // The cut: closed polylines on CUT only, segment for segment the SVG's cut layer.
        assert!(dxf.polylines.iter().all(|p| p.0 == "CUT" && p.2), "cut loops are closed, on CUT");
        let dxf_cut: Vec<Segment> = dxf
            .polylines
            .iter()
            .flat_map(|p| (0..p.1.len()).map(|i| (p.1[i], p.1[(i + 1) % p.1.len()])))
            .collect();
        let svg_cut = svg_segments(&doc, "cut");
        assert_eq!(dxf_cut.len(), svg_cut.len());
        for &s in &svg_cut {
            assert!(
                dxf_cut.iter().any(|&t| same(s, t)),
                "the cut segment {s:?} is not on the DXF's CUT layer"
            );
        }
        cuts += svg_cut.len();
        // The scores: one LINE per SVG line, each on its layer.
        for (id, layer) in [
            ("fold-mountain", "SCORE_MOUNTAIN"),
            ("fold-valley", "SCORE_VALLEY"),
            ("score-tabs", "SCORE_TAB"),
        ] {
            let svg_lines = svg_segments(&doc, id);
            let dxf_lines: Vec<Segment> = dxf.lines.iter().filter(|l| l.0 == layer).map(|l| l.1).collect();
            assert_eq!(dxf_lines.len(), svg_lines.len(), "{layer}");
            for &s in &svg_lines {
                assert!(dxf_lines.iter().any(|&t| same(s, t)), "the {id} line {s:?} is not on {layer}");
            }
            scores += svg_lines.len();
        }
        assert_eq!(dxf.lines.iter().filter(|l| !l.0.starts_with("SCORE_")).count(), 0, "lines are scores");
        let inside = |p: [f64; 2]| (0.0..=w).contains(&p[0]) && (0.0..=h).contains(&p[1]);
        assert!(dxf_cut.iter().all(|s| inside(s.0) && inside(s.1)), "the DXF's y is flipped onto the page");
    }
    assert!(cuts > 0 && scores > 0, "{cuts} cut and {scores} score segments");
    assert!(!tmp.join(&format!("nets/page-{:02}.dxf", pages + 1)).exists());
}

/// The bounding box (`x0, y0, x1, y1`) of the ink of an SVG element of the regmark layer: a rectangle, or a
/// path stroked with square caps (half the stroke width beyond its points).
fn ink_box(n: &roxmltree::Node) -> [f64; 4] {
    let num = |a: &str| n.attribute(a).unwrap().parse::<f64>().unwrap();
    if n.has_tag_name("rect") {
        return [num("x"), num("y"), num("x") + num("width"), num("y") + num("height")];
    }
    assert_eq!(n.attribute("stroke-linecap"), Some("square"));
    let half = 0.5 * num("stroke-width");
    let d = n.attribute("d").unwrap().replace(['M', 'L'], " ");
    let pts: Vec<[f64; 2]> = d
        .split_whitespace()
        .map(|xy| {
            let (x, y) = xy.split_once(',').unwrap();
            [x.parse().unwrap(), y.parse().unwrap()]
        })
        .collect();
    let (xs, ys) = (pts.iter().map(|p| p[0]), pts.iter().map(|p| p[1]));
    [
        xs.clone().fold(f64::MAX, f64::min) - half,
        ys.clone().fold(f64::MAX, f64::min) - half,
        xs.fold(f64::MIN, f64::max) + half,
        ys.fold(f64::MIN, f64::max) + half,
    ]
}

#[test]
fn print_and_cut_adds_silhouette_marks_and_keeps_their_corners_free() {
    let [w, h] = [215.9, 279.4];
    // Where inkscape-silhouette puts them, 10 mm from the edges: the 5 mm square top left, the L marks with
    // 20 mm arms top right and bottom left, 0.3 mm lines.
    let expected =
        [[10.0, 10.0, 15.0, 15.0], [w - 30.0, 10.0, w - 10.0, 30.0], [10.0, h - 30.0, 30.0, h - 10.0]];
    for mesh in [CUBE, L_PRISM] {
        let tmp = TempDir::new("papercraft-regmarks");
        let pages = papercraft(&tmp, mesh, "90", &["--print-and-cut"]);
        for page in 1..=pages {
            let svg = std::fs::read_to_string(tmp.join(&format!("nets/page-{page:02}.svg"))).unwrap();
            let doc = roxmltree::Document::parse(&svg).unwrap();
            let layer =
                doc.descendants().find(|n| n.attribute("id") == Some("regmark")).expect("a regmark layer");
            let ink = "http://www.inkscape.org/namespaces/inkscape";
            assert_eq!(layer.attribute((ink, "label")), Some("Regmarks"));
            assert_eq!(layer.attribute((ink, "groupmode")), Some("layer"));
            let marks: Vec<roxmltree::Node> = layer.children().filter(|n| n.is_element()).collect();
            assert_eq!(marks.len(), 3);
            assert_eq!(marks[0].attribute("fill"), Some("#000"), "the square is filled");
            for (m, want) in marks.iter().zip(expected) {
                let got = ink_box(m);
                assert!(got.iter().zip(want).all(|(g, w)| (g - w).abs() < 1e-6), "{got:?} ≠ {want:?}");
                if m.has_tag_name("path") {
                    assert_eq!(m.attribute("stroke-width"), Some("0.3"));
                }
            }
            // No cut line, and no footer, in the marks' corners (from the page's corner to 1 mm past the L marks).
            let corners = [[0.0, 0.0, 31.0, 31.0], [w - 31.0, 0.0, w, 31.0], [0.0, h - 31.0, 31.0, h]];
            let clear = |p: [f64; 2]| {
                corners.iter().all(|c| !(c[0]..=c[2]).contains(&p[0]) || !(c[1]..=c[3]).contains(&p[1]))
            };
            let cut = svg_segments(&doc, "cut");
            assert!(!cut.is_empty());
            assert!(cut.iter().all(|s| clear(s.0) && clear(s.1)), "a piece in a mark's corner");
            let footer =
                doc.descendants().filter(|n| n.ancestors().any(|a| a.attribute("id") == Some("footer")));
            for n in footer.filter(|n| n.has_tag_name("rect") || n.has_tag_name("text")) {
                let p =
                    [n.attribute("x").unwrap().parse().unwrap(), n.attribute("y").unwrap().parse().unwrap()];
                assert!(clear(p), "the footer at {p:?} is in a mark's corner");
            }
        }
        check_pdf_marks(&tmp.join("nets/nets.pdf"), &expected, true);
    }
    // Without the flag: no marks.
    let tmp = TempDir::new("papercraft-no-regmarks");
    papercraft(&tmp, L_PRISM, "90", &[]);
    let svg = std::fs::read_to_string(tmp.join("nets/page-01.svg")).unwrap();
    assert!(!svg.contains("regmark"));
    check_pdf_marks(&tmp.join("nets/nets.pdf"), &expected, false);
}

/// The PDF's first page of pieces (its second, after the overview) rendered by poppler's `pdftoppm`
/// (greyscale, 300 dpi): the square's middle and the L marks' arms are black with the marks, white without
/// them.
fn check_pdf_marks(pdf: &std::path::Path, marks: &[[f64; 4]; 3], present: bool) {
    let Ok(out) = std::process::Command::new("pdftoppm")
        .args(["-gray", "-r", "300", "-f", "2", "-l", "2"])
        .arg(pdf)
        .output()
    else {
        eprintln!(
            "skipping the rendered check of {}: pdftoppm is not installed (apt-get install poppler-utils)",
            pdf.display()
        );
        return;
    };
    assert!(out.status.success(), "pdftoppm: {}", String::from_utf8_lossy(&out.stderr));
    // A binary PGM: "P5", width, height, 255, then one byte per pixel.
    let data = out.stdout;
    let mut fields = Vec::new();
    let mut at = 0;
    while fields.len() < 4 {
        while data[at].is_ascii_whitespace() {
            at += 1;
        }
        let start = at;
        while !data[at].is_ascii_whitespace() {
            at += 1;
        }
        fields.push(String::from_utf8_lossy(&data[start..at]).to_string());
    }
    assert_eq!(fields[0], "P5");
    let (pw, ph) = (fields[1].parse::<usize>().unwrap(), fields[2].parse::<usize>().unwrap());
    let pixels = &data[at + 1..];
    assert_eq!(pixels.len(), pw * ph);
    let grey =
        |x_mm: f64, y_mm: f64| pixels[(y_mm / 25.4 * 300.0) as usize * pw + (x_mm / 25.4 * 300.0) as usize];
    let [sq, tr, bl] = marks;
    // The square's middle; the top right L's top arm and right arm; the bottom left L's arms (0.15 mm in).
    let probes = [
        (0.5 * (sq[0] + sq[2]), 0.5 * (sq[1] + sq[3])),
        (tr[0] + 10.0, tr[1] + 0.15),
        (tr[2] - 0.15, tr[1] + 10.0),
        (bl[0] + 0.15, bl[1] + 10.0),
        (bl[0] + 10.0, bl[3] - 0.15),
    ];
    for (x, y) in probes {
        let g = grey(x, y);
        assert!(if present { g < 96 } else { g > 200 }, "grey {g} at ({x:.2}, {y:.2}) mm; marks: {present}");
    }
}
