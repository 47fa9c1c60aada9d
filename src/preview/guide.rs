//! How to show a finished piece: the viewing distances and heights where the illusion should hold, the
//! light that helps, and the one-eye advice, from the piece's real size and depth and the relief's
//! self-occlusion onsets. Pure; the preview report, the browser viewer and the printed cards (flat print's
//! poster, papercraft overview) all use [`viewing_guide`].
//!
//! How each figure is derived (every constant is named below, with where it comes from):
//! - **Nearest distance.** The paper's analysis (and the relief's λ) assumes parallel viewing (DESIGN §1):
//!   at a distance `D` the directions from the eye to the piece's edges differ from the direction to its
//!   centre by up to `atan(L / 2D)` (`L` the larger side). The guide asks that this spread stays within
//!   [`SPREAD_SHARE`] of the yaw onset of self-occlusion (the angle where the relief starts to hide
//!   itself), so that the whole piece is still seen within the range it was made for:
//!   `D_near = L / (2 tan(SPREAD_SHARE · onset))`.
//! - **Farthest distance.** The smaller of two: the walk (a viewer who takes [`WALK_M`] sideways should turn
//!   through the yaw onset: `D = WALK_M / tan(onset)`), and sight (a hundredth of the piece's height,
//!   [`DETAIL_SHARE`], should span at least one minute of arc, what 6/6 (20/20) vision resolves:
//!   `D = (DETAIL_SHARE · H) / tan(1′)`). Never below the nearest distance.
//! - **Walking range and eye heights.** At a distance `D`, up to `D tan(yaw onset)` to either side and eye
//!   heights within `D tan(pitch onset)` of the piece's centre, where the relief is seen without hiding
//!   part of itself (the preview's area onsets of self-occlusion; [`DEFAULT_ONSET_DEG`] when none is known).
//! - **Stereo.** Two eyes `I` = [`EYE_SEPARATION_MM`] apart (the adult mean, Dodgson 2004) see the depth `d`
//!   with a relative disparity of about `I d / D²`: given at the recommended distance, to show how much
//!   the second eye tells the brain that the piece is hollow.
//! - **Light and eyes.** A single light above and in front, fixed in the room (the hollow-face illusion is
//!   stronger lit from above, Hill and Bruce 1993; the visual system assumes light from above, Ramachandran
//!   1988); one eye closed (stereo weakens the illusion, Hill and Bruce 1993); the piece upright (a hollow
//!   mask is seen convex from beyond a critical distance, which is nearer for an upright face: Papathomas
//!   and Bono 2004; the distance matters, and a face holds nearer than another shape: Hill and Bruce 1994).
//!   The light's elevation, [`LIGHT_ELEVATION_DEG`], is our choice within "from above". No figure of the
//!   papers is used as a number: the distances come from the geometry above.

use crate::math::Real;

/// The share of the yaw onset that the spread of directions across the piece may take.
pub const SPREAD_SHARE: Real = 0.25;

/// How far a viewer is expected to walk sideways, in metres, each way (a step or two).
pub const WALK_M: Real = 1.0;

/// The share of the piece's height that should stay resolvable at the farthest distance.
pub const DETAIL_SHARE: Real = 0.01;

/// The onset used when the relief's self-occlusion onsets are not known, in degrees.
pub const DEFAULT_ONSET_DEG: Real = 20.0;

/// Onsets are used up to this angle, in degrees (the preview's default sweep reaches 30°).
pub const MAX_ONSET_DEG: Real = 30.0;

/// The mean adult interpupillary distance, in mm (Dodgson 2004: about 63 mm).
pub const EYE_SEPARATION_MM: Real = 63.0;

/// The recommended light's elevation above the horizontal, in degrees.
pub const LIGHT_ELEVATION_DEG: Real = 45.0;

/// What the guide is computed from.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct GuideInput {
    /// The piece's width at its real size, in mm.
    pub width_mm: Real,
    /// The piece's height at its real size, in mm.
    pub height_mm: Real,
    /// The relief's depth (highest to lowest point), in mm.
    pub depth_mm: Real,
    /// The yaw (sideways) self-occlusion onset, in degrees, when known.
    pub yaw_onset_degrees: Option<Real>,
    /// The pitch (up and down) self-occlusion onset, in degrees, when known.
    pub pitch_onset_degrees: Option<Real>,
}

/// A published source of the guide's advice.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Source {
    /// The reference.
    pub citation: &'static str,
    /// What the guide takes from it.
    pub used_for: &'static str,
}

/// The viewing guide of a piece.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ViewingGuide {
    /// What it was computed from.
    pub input: GuideInput,
    /// The nearest viewing distance, in metres.
    pub nearest_m: Real,
    /// The farthest viewing distance, in metres.
    pub farthest_m: Real,
    /// A good distance between the two, in metres (1.5 times the nearest, at most the farthest).
    pub recommended_m: Real,
    /// The yaw range used, in degrees either side of straight on.
    pub yaw_range_degrees: Real,
    /// The pitch range used, in degrees above and below the centre.
    pub pitch_range_degrees: Real,
    /// How far to walk either side at the recommended distance, in metres.
    pub walk_half_width_m: Real,
    /// How far above or below the piece's centre the eye may be at the recommended distance, in metres.
    pub eye_height_tolerance_m: Real,
    /// The relative disparity of the relief's depth at the recommended distance, in minutes of arc.
    pub disparity_arcmin: Real,
    /// The recommended light's elevation above the horizontal, in degrees.
    pub light_elevation_degrees: Real,
    /// The advice, one short line each (the printed card's lines).
    pub lines: Vec<String>,
    /// How each figure was derived.
    pub derivation: Vec<String>,
    /// The published sources.
    pub sources: Vec<Source>,
}

/// The published sources the guide cites.
pub fn sources() -> Vec<Source> {
    vec![
        Source {
            citation: "Hill, H. and Bruce, V. (1993). Independent effects of lighting, orientation, and stereopsis on the hollow-face illusion. Perception 22(8), 887-897.",
            used_for: "lighting from above strengthens the illusion, stereo viewing (two eyes) weakens it",
        },
        Source {
            citation: "Hill, H. and Bruce, V. (1994). A comparison between the hollow-face and 'hollow-potato' illusions. Perception 23(11), 1335-1337.",
            used_for: "the illusion depends on the viewing distance, and holds nearer for a face than for another shape",
        },
        Source {
            citation: "Papathomas, T. V. and Bono, L. M. (2004). Experiments with a hollow mask and a reverspective: top-down influences in the inversion effect for 3-D stimuli. Perception 33(9), 1129-1138.",
            used_for: "a hollow mask is seen convex from beyond a critical viewing distance, nearer for an upright face than for an inverted one (hang the piece upright)",
        },
        Source {
            citation: "Ramachandran, V. S. (1988). Perception of shape from shading. Nature 331, 163-166.",
            used_for: "shading is read as if lit from above",
        },
        Source {
            citation: "Dodgson, N. A. (2004). Variation and extrema of human interpupillary distance. Proc. SPIE 5291, Stereoscopic Displays and Virtual Reality Systems XI, 36-46.",
            used_for: "the eyes' separation, about 63 mm, for the disparity",
        },
        Source {
            citation: "Tong, Liu, Zhou and Pan. Mona Lisa alive: create self-moving objects using hollow-face illusion.",
            used_for: "parallel viewing in the analysis (section 3); thin reliefs and |λ| <= 1 delay self-occlusion",
        },
    ]
}

/// The onset used for an axis: the known one (at most [`MAX_ONSET_DEG`], at least 1°) or the default.
fn onset(known: Option<Real>) -> Real {
    known.filter(|a| a.is_finite() && *a > 0.0).unwrap_or(DEFAULT_ONSET_DEG).clamp(1.0, MAX_ONSET_DEG)
}

/// A distance in metres, for the card: two significant figures.
pub fn metres(m: Real) -> String {
    if m >= 10.0 {
        format!("{m:.0} m")
    } else if m >= 1.0 {
        format!("{m:.1} m")
    } else {
        format!("{m:.2} m")
    }
}

/// The lines of the small printed card (the flat print's poster, the papercraft's overview): a heading and
/// the guide's advice, in the characters the pages' fonts have.
pub fn card_lines(guide: &ViewingGuide) -> Vec<String> {
    std::iter::once("How to show it:".to_string()).chain(guide.lines.iter().cloned()).collect()
}

/// The guide of a piece from its vertices' extents (mm; x across, y up, z depth), its onsets unknown.
pub fn guide_of_extent(lo: [Real; 3], hi: [Real; 3]) -> ViewingGuide {
    viewing_guide(&GuideInput {
        width_mm: hi[0] - lo[0],
        height_mm: hi[1] - lo[1],
        depth_mm: hi[2] - lo[2],
        yaw_onset_degrees: None,
        pitch_onset_degrees: None,
    })
}

/// The viewing guide of a piece (sizes in mm; a size that is not positive and finite counts as 1 mm).
pub fn viewing_guide(input: &GuideInput) -> ViewingGuide {
    let positive = |v: Real| if v.is_finite() && v > 0.0 { v } else { 1.0 };
    let (w, h) = (positive(input.width_mm), positive(input.height_mm));
    let depth = if input.depth_mm.is_finite() { input.depth_mm.abs() } else { 0.0 };
    let size_m = w.max(h) / 1000.0;
    let yaw = onset(input.yaw_onset_degrees);
    let pitch = onset(input.pitch_onset_degrees);
    let nearest = size_m / (2.0 * (SPREAD_SHARE * yaw).to_radians().tan());
    let walk = WALK_M / yaw.to_radians().tan();
    let sight = DETAIL_SHARE * h / 1000.0 / (1.0 / 60.0 as Real).to_radians().tan();
    let farthest = walk.min(sight).max(nearest);
    let recommended = (1.5 * nearest).min(farthest);
    let walk_half = recommended * yaw.to_radians().tan();
    let height_tolerance = recommended * pitch.to_radians().tan();
    let disparity = (EYE_SEPARATION_MM * depth / (recommended * 1000.0).powi(2)).to_degrees() * 60.0;
    let lines = vec![
        format!(
            "Stand {} to {} away (best about {}).",
            metres(nearest),
            metres(farthest),
            metres(recommended)
        ),
        format!(
            "Walk slowly up to {} to each side, eye within {} of its centre height.",
            metres(walk_half),
            metres(height_tolerance)
        ),
        format!("Light: one fixed lamp above and in front (about {LIGHT_ELEVATION_DEG:.0}° up)."),
        "Close one eye (or look through a phone camera).".to_string(),
    ];
    let derivation = vec![
        format!(
            "nearest: the piece's larger side {:.0} mm spans at most {:.1}° ({SPREAD_SHARE} of the yaw onset {yaw:.1}°) either side of its centre: L / (2 tan {:.2}°)",
            w.max(h),
            SPREAD_SHARE * yaw,
            SPREAD_SHARE * yaw
        ),
        format!(
            "farthest: the smaller of a {WALK_M} m walk turning through the onset ({walk:.2} m) and a hundredth of the height ({:.1} mm) spanning one minute of arc ({sight:.2} m)",
            DETAIL_SHARE * h
        ),
        format!(
            "walk and eye height: D tan {yaw:.1}° and D tan {pitch:.1}° at D = {recommended:.2} m (the self-occlusion onsets{})",
            if input.yaw_onset_degrees.is_some() { "" } else { " unknown: 20° assumed" }
        ),
        format!(
            "stereo: {EYE_SEPARATION_MM} mm between the eyes see the {depth:.1} mm depth with a disparity of {disparity:.1}′ at {recommended:.2} m"
        ),
    ];
    ViewingGuide {
        input: *input,
        nearest_m: nearest,
        farthest_m: farthest,
        recommended_m: recommended,
        yaw_range_degrees: yaw,
        pitch_range_degrees: pitch,
        walk_half_width_m: walk_half,
        eye_height_tolerance_m: height_tolerance,
        disparity_arcmin: disparity,
        light_elevation_degrees: LIGHT_ELEVATION_DEG,
        lines,
        derivation,
        sources: sources(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(height_mm: Real, yaw: Option<Real>) -> GuideInput {
        GuideInput {
            width_mm: 0.8 * height_mm,
            height_mm,
            depth_mm: height_mm / 40.0,
            yaw_onset_degrees: yaw,
            pitch_onset_degrees: yaw,
        }
    }

    #[test]
    fn the_range_scales_with_the_size_and_narrows_with_an_early_occlusion() {
        let small = viewing_guide(&input(100.0, Some(10.0)));
        let large = viewing_guide(&input(200.0, Some(10.0)));
        assert!((large.nearest_m / small.nearest_m - 2.0).abs() < 1e-9);
        // L / (2 tan 2.5°) for a 100 mm piece.
        assert!((small.nearest_m - 0.1 / (2.0 * 2.5f64.to_radians().tan())).abs() < 1e-9);
        assert!(small.nearest_m <= small.recommended_m && small.recommended_m <= small.farthest_m);
        let early = viewing_guide(&input(100.0, Some(5.0)));
        assert!(early.nearest_m > small.nearest_m);
        // Farther away the eyes' disparity falls with the square of the distance.
        assert!(large.disparity_arcmin > 0.0);
        let unknown = viewing_guide(&input(100.0, None));
        assert_eq!(unknown.yaw_range_degrees, DEFAULT_ONSET_DEG);
        assert_eq!(unknown.lines.len(), 4);
    }

    #[test]
    fn a_tiny_piece_never_has_its_farthest_before_its_nearest() {
        let g = viewing_guide(&GuideInput {
            width_mm: 2000.0,
            height_mm: 5.0,
            depth_mm: 1.0,
            yaw_onset_degrees: Some(2.0),
            pitch_onset_degrees: None,
        });
        assert!(g.farthest_m >= g.nearest_m && g.recommended_m >= g.nearest_m);
        assert!(g.lines.iter().all(|l| !l.contains("NaN")));
    }
}
