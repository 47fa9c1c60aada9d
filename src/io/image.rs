//! Image codecs: bytes in, bytes out.
//!
//! PNG through the `png` crate (16-bit grey height maps, 8-bit grey masks, RGB8 pictures) and JPEG decoding
//! through `zune-jpeg` (textures).
//!
//! Every decoder checks the size an image claims in its header against [`ImageLimits`] before it allocates
//! any pixel buffer (a 69-byte PNG may claim 65535 × 65535 pixels of 8 bytes), and a truncated or corrupt
//! image is an error, never a picture with grey or black rows. The default budget is [`DEFAULT_MAX_PIXELS`];
//! the environment variable [`MAX_PIXELS_VAR`] sets another.

use crate::error::{Error, ErrorKind, Result};
use crate::mesh::Texture;
use std::io::Cursor;

/// An 8-bit RGB picture, row-major from the top.
#[derive(Clone, Debug, PartialEq)]
pub struct RgbImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// The pixels (`width * height` entries).
    pub pixels: Vec<[u8; 3]>,
}

/// A decoded single-channel image, scaled to [0, 65535] whatever its bit depth.
#[derive(Clone, Debug, PartialEq)]
pub struct GreyImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// The samples (`width * height` entries).
    pub samples: Vec<u16>,
    /// The bit depth stored in the file (8 or 16).
    pub bit_depth: u8,
}

fn encode(
    width: usize,
    height: usize,
    color: png::ColorType,
    depth: png::BitDepth,
    data: &[u8],
) -> Result<Vec<u8>> {
    encode_with(width, height, color, depth, data, None)
}

fn encode_with(
    width: usize,
    height: usize,
    color: png::ColorType,
    depth: png::BitDepth,
    data: &[u8],
    dims: Option<png::PixelDimensions>,
) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    let internal = |e: png::EncodingError| Error::with_source(ErrorKind::Internal, "png encoding failed", e);
    let mut encoder = png::Encoder::new(&mut out, width as u32, height as u32);
    encoder.set_color(color);
    encoder.set_depth(depth);
    encoder.set_compression(png::Compression::Fast);
    encoder.set_pixel_dims(dims);
    let mut writer = encoder.write_header().map_err(internal)?;
    writer.write_image_data(data).map_err(internal)?;
    writer.finish().map_err(internal)?;
    Ok(out)
}

/// Encodes 16-bit greyscale samples as PNG.
pub fn encode_grey16(width: usize, height: usize, samples: &[u16]) -> Result<Vec<u8>> {
    let data: Vec<u8> = samples.iter().flat_map(|s| s.to_be_bytes()).collect();
    encode(width, height, png::ColorType::Grayscale, png::BitDepth::Sixteen, &data)
}

/// Encodes 8-bit greyscale samples as PNG.
pub fn encode_grey8(width: usize, height: usize, samples: &[u8]) -> Result<Vec<u8>> {
    encode(width, height, png::ColorType::Grayscale, png::BitDepth::Eight, samples)
}

/// Encodes an RGB8 picture as PNG that says its print resolution (the `pHYs` chunk, in pixels per metre),
/// so that image viewers and printers print it at its true size.
pub fn encode_rgb8_dpi(image: &RgbImage, dpi: f64) -> Result<Vec<u8>> {
    let data: Vec<u8> = image.pixels.iter().flatten().copied().collect();
    let ppm = (dpi / 0.0254).round() as u32;
    let dims = png::PixelDimensions { xppu: ppm, yppu: ppm, unit: png::Unit::Meter };
    encode_with(image.width, image.height, png::ColorType::Rgb, png::BitDepth::Eight, &data, Some(dims))
}

/// The print resolution a PNG says it has (from `pHYs`), in dots per inch.
pub fn png_dpi(bytes: &[u8]) -> Result<Option<[f64; 2]>> {
    let decoder = png::Decoder::new(Cursor::new(bytes));
    let reader = decoder
        .read_info()
        .map_err(|e| Error::with_source(ErrorKind::Parse, "not a readable PNG image", e))?;
    Ok(reader.info().pixel_dims.and_then(|d| match d.unit {
        png::Unit::Meter => Some([d.xppu as f64 * 0.0254, d.yppu as f64 * 0.0254]),
        png::Unit::Unspecified => None,
    }))
}

/// Encodes an RGB8 picture as PNG.
pub fn encode_rgb8(image: &RgbImage) -> Result<Vec<u8>> {
    let data: Vec<u8> = image.pixels.iter().flatten().copied().collect();
    encode(image.width, image.height, png::ColorType::Rgb, png::BitDepth::Eight, &data)
}

/// The default most pixels of a decoded image: 2^28 (16384 × 16384).
pub const DEFAULT_MAX_PIXELS: u64 = 1 << 28;
/// The environment variable that sets the most pixels of a decoded image.
pub const MAX_PIXELS_VAR: &str = "HOLLOWFACE_MAX_PIXELS";
/// The decoded bytes allowed per pixel of the budget (RGBA8; a 16-bit RGB image needs a larger budget).
const BYTES_PER_PIXEL: u64 = 4;

/// How large an image the decoders accept, checked from the header before any pixel buffer is allocated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ImageLimits {
    /// The most pixels (width × height).
    pub max_pixels: u64,
    /// The most bytes of the decoded pixels, as the decoder holds them (channels × bit depth).
    pub max_bytes: u64,
}

impl Default for ImageLimits {
    fn default() -> ImageLimits {
        ImageLimits::with_pixels(DEFAULT_MAX_PIXELS)
    }
}

impl ImageLimits {
    /// A budget of `max_pixels` pixels and 4 bytes per pixel.
    pub fn with_pixels(max_pixels: u64) -> ImageLimits {
        ImageLimits { max_pixels, max_bytes: max_pixels.saturating_mul(BYTES_PER_PIXEL) }
    }

    /// The budget set by [`MAX_PIXELS_VAR`], or the default.
    pub fn from_env() -> Result<ImageLimits> {
        let Some(value) = std::env::var_os(MAX_PIXELS_VAR) else { return Ok(ImageLimits::default()) };
        let text = value.to_string_lossy();
        match text.trim().parse::<u64>() {
            Ok(n) if n > 0 => Ok(ImageLimits::with_pixels(n)),
            _ => Err(Error::new(
                ErrorKind::InvalidOptions,
                format!(
                    "{MAX_PIXELS_VAR}=`{text}` is not a pixel count: give a whole number of pixels such as {}",
                    DEFAULT_MAX_PIXELS * 4
                ),
            )),
        }
    }

    /// Checks the size an image claims; `what` describes its pixels (`16-bit RGBA`).
    fn check(&self, width: u64, height: u64, bytes_per_pixel: u64, what: &str) -> Result<()> {
        let pixels = width.saturating_mul(height);
        let bytes = pixels.saturating_mul(bytes_per_pixel);
        if pixels <= self.max_pixels && bytes <= self.max_bytes {
            return Ok(());
        }
        Err(Error::new(
            ErrorKind::Parse,
            format!(
                "the image claims {width} × {height} pixels ({what}, {} to decode), more than hollowface decodes ({} pixels, {}); if the image is right, set {MAX_PIXELS_VAR} to a larger pixel count (and have the memory)",
                crate::io::fs::human_bytes(bytes),
                self.max_pixels,
                crate::io::fs::human_bytes(self.max_bytes)
            ),
        ))
    }
}

fn png_pixels_in_words(info: &png::Info) -> String {
    let depth = match info.bit_depth {
        png::BitDepth::Sixteen => 16,
        png::BitDepth::Eight => 8,
        png::BitDepth::Four => 4,
        png::BitDepth::Two => 2,
        png::BitDepth::One => 1,
    };
    let color = match info.color_type {
        png::ColorType::Grayscale => "grey",
        png::ColorType::GrayscaleAlpha => "grey and alpha",
        png::ColorType::Rgb => "RGB",
        png::ColorType::Rgba => "RGBA",
        png::ColorType::Indexed => "palette",
    };
    format!("{depth}-bit {color}")
}

fn decode_png_raw(bytes: &[u8], expand: bool, limits: &ImageLimits) -> Result<(png::OutputInfo, Vec<u8>)> {
    let parse = |e: png::DecodingError| Error::with_source(ErrorKind::Parse, "not a readable PNG image", e);
    let mut decoder = png::Decoder::new(Cursor::new(bytes));
    if expand {
        decoder.set_transformations(png::Transformations::EXPAND);
    }
    let mut reader = decoder.read_info().map_err(parse)?;
    let size =
        reader.output_buffer_size().ok_or_else(|| Error::new(ErrorKind::Parse, "png image too large"))?;
    let info = reader.info();
    let (width, height) = (info.width as u64, info.height as u64);
    let per_pixel = (size as u64).div_ceil(width.saturating_mul(height).max(1));
    limits.check(width, height, per_pixel, &png_pixels_in_words(info))?;
    let mut buf = vec![0; size];
    let info = reader.next_frame(&mut buf).map_err(parse)?;
    buf.truncate(info.line_size * info.height as usize);
    Ok((info, buf))
}

/// Decodes a greyscale PNG (8 or 16 bits; other depths are expanded) into 16-bit samples, within the
/// limits of [`ImageLimits::from_env`].
pub fn decode_grey(bytes: &[u8]) -> Result<GreyImage> {
    decode_grey_with(bytes, &ImageLimits::from_env()?)
}

/// Decodes a greyscale PNG within the given limits.
pub fn decode_grey_with(bytes: &[u8], limits: &ImageLimits) -> Result<GreyImage> {
    let (info, buf) = decode_png_raw(bytes, true, limits)?;
    if info.color_type != png::ColorType::Grayscale {
        return Err(Error::new(
            ErrorKind::Parse,
            format!("expected a greyscale png, found {:?}", info.color_type),
        ));
    }
    let (width, height) = (info.width as usize, info.height as usize);
    let samples: Vec<u16> = match info.bit_depth {
        png::BitDepth::Sixteen => buf.chunks_exact(2).map(|c| u16::from_be_bytes([c[0], c[1]])).collect(),
        _ => buf.iter().map(|&b| b as u16 * 257).collect(),
    };
    let bit_depth = if info.bit_depth == png::BitDepth::Sixteen { 16 } else { 8 };
    Ok(GreyImage { width, height, samples, bit_depth })
}

/// Decodes any PNG into RGB8 (grey is replicated, alpha dropped, 16 bits reduced), within the limits of
/// [`ImageLimits::from_env`].
pub fn decode_png_rgb8(bytes: &[u8]) -> Result<RgbImage> {
    decode_png_rgb8_with(bytes, &ImageLimits::from_env()?)
}

/// Decodes any PNG into RGB8 within the given limits.
pub fn decode_png_rgb8_with(bytes: &[u8], limits: &ImageLimits) -> Result<RgbImage> {
    let (info, buf) = decode_png_raw(bytes, true, limits)?;
    let (width, height) = (info.width as usize, info.height as usize);
    let depth_bytes = if info.bit_depth == png::BitDepth::Sixteen { 2 } else { 1 };
    let channels = info.color_type.samples();
    let stride = channels * depth_bytes;
    let mut pixels = Vec::with_capacity(width * height);
    for row in buf.chunks_exact(info.line_size) {
        for px in row[..width * stride].chunks_exact(stride) {
            let s = |k: usize| px[k * depth_bytes];
            pixels.push(match channels {
                1 | 2 => [s(0); 3],
                _ => [s(0), s(1), s(2)],
            });
        }
    }
    Ok(RgbImage { width, height, pixels })
}

/// True when the JPEG's last scan is followed by its end-of-image marker: entropy-coded data stuffs every
/// `FF` byte, so the markers `FF DA` (start of scan) and `FF D9` (end of image) appear only as markers.
fn jpeg_is_complete(bytes: &[u8]) -> bool {
    let last = |marker: u8| bytes.windows(2).rposition(|w| w == [0xFF, marker]);
    match (last(0xDA), last(0xD9)) {
        (Some(scan), Some(end)) => end > scan,
        _ => false,
    }
}

/// Decodes a JPEG into RGB8 within the limits of [`ImageLimits::from_env`]; a truncated or corrupt file
/// is an error.
pub fn decode_jpeg_rgb8(bytes: &[u8]) -> Result<RgbImage> {
    decode_jpeg_rgb8_with(bytes, &ImageLimits::from_env()?)
}

/// Decodes a JPEG into RGB8 within the given limits.
pub fn decode_jpeg_rgb8_with(bytes: &[u8], limits: &ImageLimits) -> Result<RgbImage> {
    use zune_core::{bytestream::ZCursor, colorspace::ColorSpace, options::DecoderOptions};
    let parse = |e: zune_jpeg::errors::DecodeErrors| {
        Error::new(ErrorKind::Parse, format!("not a readable JPEG image ({})", e.to_string().trim()))
    };
    // Strict: a corrupt or short scan is an error, not rows of grey. The size limits are ours, below.
    let options = DecoderOptions::default()
        .jpeg_set_out_colorspace(ColorSpace::RGB)
        .set_strict_mode(true)
        .set_max_width(usize::from(u16::MAX))
        .set_max_height(usize::from(u16::MAX));
    let mut decoder = zune_jpeg::JpegDecoder::new_with_options(ZCursor::new(bytes), options);
    decoder.decode_headers().map_err(parse)?;
    let (width, height) =
        decoder.dimensions().ok_or_else(|| Error::new(ErrorKind::Parse, "jpeg without dimensions"))?;
    limits.check(width as u64, height as u64, 3, "8-bit RGB")?;
    if !jpeg_is_complete(bytes) {
        return Err(Error::new(
            ErrorKind::Parse,
            "not a complete JPEG image (it ends before its end-of-image marker: the file is truncated)",
        ));
    }
    let data = decoder.decode().map_err(parse)?;
    if data.len() != width * height * 3 {
        return Err(Error::new(ErrorKind::Parse, "jpeg decoded to an unexpected size"));
    }
    let pixels = data.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    Ok(RgbImage { width, height, pixels })
}

/// Decodes a PNG or JPEG picture (told apart by their signatures) into RGB8, within the limits of
/// [`ImageLimits::from_env`].
pub fn decode_picture(bytes: &[u8]) -> Result<RgbImage> {
    decode_picture_with(bytes, &ImageLimits::from_env()?)
}

/// Decodes a PNG or JPEG picture within the given limits.
pub fn decode_picture_with(bytes: &[u8], limits: &ImageLimits) -> Result<RgbImage> {
    if bytes.starts_with(b"\x89PNG") {
        decode_png_rgb8_with(bytes, limits)
    } else if bytes.starts_with(&[0xFF, 0xD8]) {
        decode_jpeg_rgb8_with(bytes, limits)
    } else {
        Err(Error::new(ErrorKind::Parse, "not a PNG or JPEG image"))
    }
}

/// Decodes a PNG or JPEG picture into a texture.
pub fn decode_texture(bytes: &[u8]) -> Result<Texture> {
    let image = decode_picture(bytes)?;
    Texture::new(image.width, image.height, image.pixels)
        .ok_or_else(|| Error::new(ErrorKind::Parse, "the image is empty"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grey16_round_trip() {
        let samples: Vec<u16> = (0..12).map(|i| i * 5000).collect();
        let png = encode_grey16(4, 3, &samples).unwrap();
        let back = decode_grey(&png).unwrap();
        assert_eq!((back.width, back.height, back.bit_depth), (4, 3, 16));
        assert_eq!(back.samples, samples);
    }

    #[test]
    fn rgb_round_trip() {
        let image = RgbImage { width: 2, height: 1, pixels: vec![[1, 2, 3], [250, 128, 0]] };
        let back = decode_picture(&encode_rgb8(&image).unwrap()).unwrap();
        assert_eq!(back, image);
    }

    #[test]
    fn not_an_image() {
        assert_eq!(decode_picture(b"hello").unwrap_err().kind(), ErrorKind::Parse);
        assert_eq!(decode_picture(b"\x89PNG broken").unwrap_err().kind(), ErrorKind::Parse);
    }
}
