//! Animated GIF encoding of preview sweeps.

use crate::error::{Error, ErrorKind, Result};
use crate::io::image::RgbImage;

/// Encodes frames as a looping GIF, each shown for `delay_ms`; with `ping_pong` the sweep plays forward then
/// back (the frames in between are not repeated at the ends). All frames must have the first one's size.
pub fn encode_gif(frames: &[RgbImage], delay_ms: u32, ping_pong: bool) -> Result<Vec<u8>> {
    let first =
        frames.first().ok_or_else(|| Error::new(ErrorKind::InvalidOptions, "no frames to animate"))?;
    let (w, h) = (first.width, first.height);
    if w > u16::MAX as usize || h > u16::MAX as usize {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            "frames too large for a GIF (at most 65535 pixels a side)",
        ));
    }
    if frames.iter().any(|f| (f.width, f.height) != (w, h)) {
        return Err(Error::new(ErrorKind::Internal, "gif frames differ in size"));
    }
    let internal = |e: gif::EncodingError| Error::with_source(ErrorKind::Internal, "gif encoding failed", e);
    let delay = (delay_ms / 10).clamp(2, u16::MAX as u32) as u16;
    let encoded: Vec<gif::Frame> = {
        use rayon::prelude::*;
        frames
            .par_iter()
            .map(|f| {
                let rgb: Vec<u8> = f.pixels.iter().flatten().copied().collect();
                let mut frame = gif::Frame::from_rgb_speed(w as u16, h as u16, &rgb, 10);
                frame.delay = delay;
                frame
            })
            .collect()
    };
    let mut order: Vec<usize> = (0..encoded.len()).collect();
    if ping_pong && encoded.len() > 2 {
        order.extend((1..encoded.len() - 1).rev());
    }
    let mut out = Vec::new();
    {
        let mut encoder = gif::Encoder::new(&mut out, w as u16, h as u16, &[]).map_err(internal)?;
        encoder.set_repeat(gif::Repeat::Infinite).map_err(internal)?;
        for k in order {
            encoder.write_frame(&encoded[k]).map_err(internal)?;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ping_pong_frame_count() {
        let frame = |v: u8| RgbImage { width: 4, height: 3, pixels: vec![[v, v, v]; 12] };
        let bytes = encode_gif(&[frame(0), frame(100), frame(200)], 100, true).unwrap();
        assert!(bytes.starts_with(b"GIF89a"));
        let mut options = gif::DecodeOptions::new();
        options.set_color_output(gif::ColorOutput::RGBA);
        let mut decoder = options.read_info(&bytes[..]).unwrap();
        let mut count = 0;
        while decoder.read_next_frame().unwrap().is_some() {
            count += 1;
        }
        assert_eq!(count, 4);
    }
}
