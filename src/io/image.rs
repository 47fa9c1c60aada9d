//! Image codecs: bytes in, bytes out.
//!
//! PNG through the `png` crate (16-bit grey height maps, 8-bit grey masks, RGB8 pictures) and JPEG decoding
//! through `zune-jpeg` (textures).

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

fn decode_png_raw(bytes: &[u8], expand: bool) -> Result<(png::OutputInfo, Vec<u8>)> {
    let parse = |e: png::DecodingError| Error::with_source(ErrorKind::Parse, "not a readable PNG image", e);
    let mut decoder = png::Decoder::new(Cursor::new(bytes));
    if expand {
        decoder.set_transformations(png::Transformations::EXPAND);
    }
    let mut reader = decoder.read_info().map_err(parse)?;
    let size =
        reader.output_buffer_size().ok_or_else(|| Error::new(ErrorKind::Parse, "png image too large"))?;
    let mut buf = vec![0; size];
    let info = reader.next_frame(&mut buf).map_err(parse)?;
    buf.truncate(info.line_size * info.height as usize);
    Ok((info, buf))
}

/// Decodes a greyscale PNG (8 or 16 bits; other depths are expanded) into 16-bit samples.
pub fn decode_grey(bytes: &[u8]) -> Result<GreyImage> {
    let (info, buf) = decode_png_raw(bytes, true)?;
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

/// Decodes any PNG into RGB8 (grey is replicated, alpha dropped, 16 bits reduced).
pub fn decode_png_rgb8(bytes: &[u8]) -> Result<RgbImage> {
    let (info, buf) = decode_png_raw(bytes, true)?;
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

/// Decodes a JPEG into RGB8.
pub fn decode_jpeg_rgb8(bytes: &[u8]) -> Result<RgbImage> {
    use zune_core::{bytestream::ZCursor, colorspace::ColorSpace, options::DecoderOptions};
    let options = DecoderOptions::default().jpeg_set_out_colorspace(ColorSpace::RGB);
    let mut decoder = zune_jpeg::JpegDecoder::new_with_options(ZCursor::new(bytes), options);
    let data = decoder
        .decode()
        .map_err(|e| Error::new(ErrorKind::Parse, format!("not a readable JPEG image: {e:?}")))?;
    let (width, height) =
        decoder.dimensions().ok_or_else(|| Error::new(ErrorKind::Parse, "jpeg without dimensions"))?;
    if data.len() != width * height * 3 {
        return Err(Error::new(ErrorKind::Parse, "jpeg decoded to an unexpected size"));
    }
    let pixels = data.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    Ok(RgbImage { width, height, pixels })
}

/// Decodes a PNG or JPEG picture (told apart by their signatures) into RGB8.
pub fn decode_picture(bytes: &[u8]) -> Result<RgbImage> {
    if bytes.starts_with(b"\x89PNG") {
        decode_png_rgb8(bytes)
    } else if bytes.starts_with(&[0xFF, 0xD8]) {
        decode_jpeg_rgb8(bytes)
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
