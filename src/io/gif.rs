//! Animated GIF encoding of preview sweeps: [`GifEncoder`] takes the frames one at a time (a frame's pixels
//! are not kept once it is added), [`encode_gif`] a whole sweep at once.

use crate::error::{Error, ErrorKind, Result};
use crate::io::image::RgbImage;

fn internal(e: gif::EncodingError) -> Error {
    Error::with_source(ErrorKind::Internal, "gif encoding failed", e)
}

/// A looping GIF written frame by frame, each frame shown for the same delay; with `ping_pong` the sweep
/// plays forward then back (the frames in between are not repeated at the ends), so the frames after the
/// first are kept, quantised and LZW-compressed, until [`GifEncoder::finish`] writes them again in reverse.
pub struct GifEncoder {
    encoder: gif::Encoder<Vec<u8>>,
    width: usize,
    height: usize,
    delay: u16,
    ping_pong: bool,
    /// Compressed frames after the first, for the way back.
    kept: Vec<gif::Frame<'static>>,
    count: usize,
}

impl GifEncoder {
    /// A GIF of frames of `width × height` pixels, each shown for `delay_ms`.
    pub fn new(width: usize, height: usize, delay_ms: u32, ping_pong: bool) -> Result<GifEncoder> {
        if width > u16::MAX as usize || height > u16::MAX as usize {
            return Err(Error::new(
                ErrorKind::InvalidOptions,
                "frames too large for a GIF (at most 65535 pixels a side)",
            ));
        }
        let mut encoder =
            gif::Encoder::new(Vec::new(), width as u16, height as u16, &[]).map_err(internal)?;
        encoder.set_repeat(gif::Repeat::Infinite).map_err(internal)?;
        let delay = (delay_ms / 10).clamp(2, u16::MAX as u32) as u16;
        Ok(GifEncoder { encoder, width, height, delay, ping_pong, kept: Vec::new(), count: 0 })
    }

    /// The frame's palette (NeuQuant when it has more than 256 colours) and its indices, LZW-compressed.
    fn quantize(&self, image: &RgbImage) -> Result<gif::Frame<'static>> {
        if (image.width, image.height) != (self.width, self.height) {
            return Err(Error::new(ErrorKind::Internal, "gif frames differ in size"));
        }
        Ok(quantize(image, self.delay))
    }

    fn add_quantized(&mut self, frame: gif::Frame<'static>) -> Result<()> {
        self.encoder.write_lzw_pre_encoded_frame(&frame).map_err(internal)?;
        if self.ping_pong && self.count > 0 {
            self.kept.push(frame);
        }
        self.count += 1;
        Ok(())
    }

    /// Adds the next frame (of the encoder's size).
    pub fn add(&mut self, image: &RgbImage) -> Result<()> {
        let frame = self.quantize(image)?;
        self.add_quantized(frame)
    }

    /// Writes the way back (with `ping_pong`) and the trailer, and returns the file's bytes.
    pub fn finish(mut self) -> Result<Vec<u8>> {
        if self.count == 0 {
            return Err(Error::new(ErrorKind::InvalidOptions, "no frames to animate"));
        }
        // Back from the last but one frame to the second.
        self.kept.pop();
        while let Some(frame) = self.kept.pop() {
            self.encoder.write_lzw_pre_encoded_frame(&frame).map_err(internal)?;
        }
        self.encoder.into_inner().map_err(internal)
    }
}

fn quantize(image: &RgbImage, delay: u16) -> gif::Frame<'static> {
    let rgb: Vec<u8> = image.pixels.iter().flatten().copied().collect();
    let mut frame = gif::Frame::from_rgb_speed(image.width as u16, image.height as u16, &rgb, 10);
    frame.delay = delay;
    frame.make_lzw_pre_encoded();
    frame
}

/// Encodes frames as a looping GIF, each shown for `delay_ms`; with `ping_pong` the sweep plays forward then
/// back (the frames in between are not repeated at the ends). All frames must have the first one's size. The
/// frames are quantised in parallel; the bytes are those of [`GifEncoder`] fed the same frames.
pub fn encode_gif(frames: &[RgbImage], delay_ms: u32, ping_pong: bool) -> Result<Vec<u8>> {
    let first =
        frames.first().ok_or_else(|| Error::new(ErrorKind::InvalidOptions, "no frames to animate"))?;
    let mut encoder = GifEncoder::new(first.width, first.height, delay_ms, ping_pong)?;
    let encoded: Vec<gif::Frame<'static>> = {
        use rayon::prelude::*;
        frames.par_iter().map(|f| encoder.quantize(f)).collect::<Result<_>>()?
    };
    for frame in encoded {
        encoder.add_quantized(frame)?;
    }
    encoder.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(v: u8) -> RgbImage {
        RgbImage { width: 4, height: 3, pixels: vec![[v, v, v]; 12] }
    }

    fn frame_count(bytes: &[u8]) -> usize {
        let mut options = gif::DecodeOptions::new();
        options.set_color_output(gif::ColorOutput::RGBA);
        let mut decoder = options.read_info(bytes).unwrap();
        let mut count = 0;
        while decoder.read_next_frame().unwrap().is_some() {
            count += 1;
        }
        count
    }

    #[test]
    fn ping_pong_frame_count() {
        let bytes = encode_gif(&[frame(0), frame(100), frame(200)], 100, true).unwrap();
        assert!(bytes.starts_with(b"GIF89a"));
        assert_eq!(frame_count(&bytes), 4);
        assert_eq!(frame_count(&encode_gif(&[frame(0), frame(100)], 100, true).unwrap()), 2);
        assert_eq!(frame_count(&encode_gif(&[frame(0)], 100, true).unwrap()), 1);
        assert_eq!(frame_count(&encode_gif(&[frame(0), frame(9), frame(100)], 100, false).unwrap()), 3);
    }

    #[test]
    fn frame_by_frame_is_the_same_file() {
        // Many colours, so that NeuQuant runs.
        let picture = |shift: usize| RgbImage {
            width: 40,
            height: 30,
            pixels: (0..1200)
                .map(|k| [(k * 7 + shift) as u8, (k * 13) as u8, (k / 5 + shift) as u8])
                .collect(),
        };
        let frames: Vec<RgbImage> = (0..5).map(|k| picture(20 * k)).collect();
        let whole = encode_gif(&frames, 120, true).unwrap();
        let mut encoder = GifEncoder::new(40, 30, 120, true).unwrap();
        for f in &frames {
            encoder.add(f).unwrap();
        }
        assert_eq!(encoder.finish().unwrap(), whole);
        assert_eq!(frame_count(&whole), 8);
        let mut encoder = GifEncoder::new(40, 30, 120, true).unwrap();
        assert!(encoder.add(&frame(0)).is_err(), "a frame of another size is refused");
    }
}
