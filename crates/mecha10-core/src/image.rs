//! Camera frames: the one [`Image`] type and its one wire layout, `M10I`.
//!
//! Every publisher of `/camera/rgb` (the simulation bridge, `@mecha10/camera`) writes this
//! layout and every reader (the vision nodes, `mecha10 topics echo`) reads it, so a frame from
//! the simulator and one from a real camera are interchangeable:
//!
//! | bytes | field |
//! |---|---|
//! | 0..4 | `M10I` |
//! | 4..8 | width, u32 little-endian |
//! | 8..12 | height, u32 little-endian |
//! | 12..20 | capture time, ns, u64 little-endian |
//! | 20..24 | encoding, u32 little-endian: 1 = rgb8, 2 = jpeg, 3 = png |
//! | 24.. | the pixels (rgb8: `width * height * 3` bytes, row-major) or the compressed file |
//!
//! With the `codecs` feature, [`Image::to_rgb8`] decodes JPEG and PNG frames and
//! [`Image::encode`] compresses raw ones.

/// How an [`Image`]'s bytes hold its pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum ImageEncoding {
    /// R, G, B per pixel, row-major, no padding.
    #[default]
    Rgb8,
    /// A JPEG file.
    Jpeg,
    /// A PNG file.
    Png,
}

impl ImageEncoding {
    /// The code in the frame header.
    pub fn code(self) -> u32 {
        match self {
            ImageEncoding::Rgb8 => 1,
            ImageEncoding::Jpeg => 2,
            ImageEncoding::Png => 3,
        }
    }

    /// The encoding a frame header's code names.
    pub fn from_code(code: u32) -> Option<ImageEncoding> {
        match code {
            1 => Some(ImageEncoding::Rgb8),
            2 => Some(ImageEncoding::Jpeg),
            3 => Some(ImageEncoding::Png),
            _ => None,
        }
    }

    /// `rgb8`, `jpeg` or `png`, as configs and `topics echo` spell it.
    pub fn name(self) -> &'static str {
        match self {
            ImageEncoding::Rgb8 => "rgb8",
            ImageEncoding::Jpeg => "jpeg",
            ImageEncoding::Png => "png",
        }
    }
}

impl std::fmt::Display for ImageEncoding {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A camera frame: raw 8-bit RGB, or a JPEG or PNG file of `width` by `height` pixels.
///
/// On the bus an image is raw bytes (see [`Image::to_bytes`]), never a JSON number array.
#[derive(Clone, PartialEq, Eq, Default)]
pub struct Image {
    /// Pixels per row.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Capture time, nanoseconds on the publisher's clock.
    pub timestamp_ns: u64,
    /// How [`data`](Image::data) holds the pixels.
    pub encoding: ImageEncoding,
    /// Rgb8: `width * height * 3` bytes, R, G, B per pixel. Jpeg, Png: the file.
    pub data: Vec<u8>,
}

impl std::fmt::Debug for Image {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "Image({}x{} {}, {} bytes)",
            self.width,
            self.height,
            self.encoding,
            self.data.len()
        )
    }
}

const IMAGE_MAGIC: &[u8; 4] = b"M10I";

/// Bytes before the pixels in a frame.
pub const IMAGE_HEADER_BYTES: usize = 4 + 4 + 4 + 8 + 4;

/// Why a byte string is not an [`Image`], or an image cannot be decoded or encoded.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ImageDecodeError {
    /// Too short, or not starting with the image marker.
    #[error("not an image frame (missing or short `M10I` header)")]
    NotAnImage,
    /// An encoding this build does not know.
    #[error("unknown image encoding code {0} (known: 1 = rgb8, 2 = jpeg, 3 = png)")]
    UnknownEncoding(u32),
    /// The pixel data does not fit the declared size.
    #[error("image of {width}x{height} needs {expected} bytes of pixels, found {found}")]
    WrongSize {
        /// Declared width.
        width: u32,
        /// Declared height.
        height: u32,
        /// Bytes the size implies.
        expected: usize,
        /// Bytes present.
        found: usize,
    },
    /// A JPEG or PNG file whose pixels are not the size its frame header declares.
    #[error("{encoding} frame declares {width}x{height} but its file holds {found_width}x{found_height}")]
    SizeMismatch {
        /// The frame's encoding.
        encoding: ImageEncoding,
        /// Declared width.
        width: u32,
        /// Declared height.
        height: u32,
        /// The file's width.
        found_width: u32,
        /// The file's height.
        found_height: u32,
    },
    /// The compressed file could not be decoded or encoded.
    #[error("{encoding} codec: {message}")]
    Codec {
        /// The frame's encoding.
        encoding: ImageEncoding,
        /// What the codec said.
        message: String,
    },
    /// This build was made without the `codecs` feature.
    #[error("{0} frames need mecha10-core's `codecs` feature")]
    NoCodec(ImageEncoding),
}

impl Image {
    /// A black raw image.
    pub fn new(width: u32, height: u32) -> Image {
        Image {
            width,
            height,
            timestamp_ns: 0,
            encoding: ImageEncoding::Rgb8,
            data: vec![0; rgb8_len(width, height)],
        }
    }

    /// The length of this image's frame: [`IMAGE_HEADER_BYTES`] plus its data.
    pub fn frame_len(&self) -> usize {
        IMAGE_HEADER_BYTES + self.data.len()
    }

    /// The frame layout on the bus (see the module's table).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = vec![0; self.frame_len()];
        self.write_frame(&mut out);
        out
    }

    /// Writes the frame into `out`, which must be exactly [`Image::frame_len`] bytes: a
    /// publisher can write straight into a bus buffer, without building the frame first.
    ///
    /// # Panics
    /// When `out` is not [`Image::frame_len`] bytes long.
    pub fn write_frame(&self, out: &mut [u8]) {
        out[..4].copy_from_slice(IMAGE_MAGIC);
        out[4..8].copy_from_slice(&self.width.to_le_bytes());
        out[8..12].copy_from_slice(&self.height.to_le_bytes());
        out[12..20].copy_from_slice(&self.timestamp_ns.to_le_bytes());
        out[20..24].copy_from_slice(&self.encoding.code().to_le_bytes());
        out[IMAGE_HEADER_BYTES..].copy_from_slice(&self.data);
    }

    /// Reads a frame written by [`Image::to_bytes`]. A raw frame's size is checked against
    /// its header; a compressed one's when it is decoded ([`Image::to_rgb8`]).
    pub fn from_bytes(bytes: &[u8]) -> Result<Image, ImageDecodeError> {
        let header = bytes
            .get(..IMAGE_HEADER_BYTES)
            .filter(|h| &h[..4] == IMAGE_MAGIC)
            .ok_or(ImageDecodeError::NotAnImage)?;
        let u32_at = |at: usize| {
            u32::from_le_bytes([header[at], header[at + 1], header[at + 2], header[at + 3]])
        };
        let width = u32_at(4);
        let height = u32_at(8);
        let mut ts = [0u8; 8];
        ts.copy_from_slice(&header[12..20]);
        let code = u32_at(20);
        let encoding =
            ImageEncoding::from_code(code).ok_or(ImageDecodeError::UnknownEncoding(code))?;
        let data = &bytes[IMAGE_HEADER_BYTES..];
        if encoding == ImageEncoding::Rgb8 {
            let expected = rgb8_len(width, height);
            if data.len() != expected {
                return Err(ImageDecodeError::WrongSize {
                    width,
                    height,
                    expected,
                    found: data.len(),
                });
            }
        }
        Ok(Image {
            width,
            height,
            timestamp_ns: u64::from_le_bytes(ts),
            encoding,
            data: data.to_vec(),
        })
    }

    /// The pixel at column `x`, row `y` of a raw image; `None` outside it or when the image
    /// is compressed.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        if self.encoding != ImageEncoding::Rgb8 || x >= self.width || y >= self.height {
            return None;
        }
        let i = (y as usize * self.width as usize + x as usize) * 3;
        let p = self.data.get(i..i + 3)?;
        Some([p[0], p[1], p[2]])
    }

    /// This image as raw RGB: itself when it is raw, else its file decoded, with the decoded
    /// size checked against the header.
    pub fn to_rgb8(&self) -> Result<std::borrow::Cow<'_, Image>, ImageDecodeError> {
        match self.encoding {
            ImageEncoding::Rgb8 => Ok(std::borrow::Cow::Borrowed(self)),
            encoding => {
                let (width, height, data) = codecs::decode(encoding, &self.data)?;
                if (width, height) != (self.width, self.height) {
                    return Err(ImageDecodeError::SizeMismatch {
                        encoding,
                        width: self.width,
                        height: self.height,
                        found_width: width,
                        found_height: height,
                    });
                }
                Ok(std::borrow::Cow::Owned(Image {
                    width,
                    height,
                    timestamp_ns: self.timestamp_ns,
                    encoding: ImageEncoding::Rgb8,
                    data,
                }))
            }
        }
    }

    /// This image in `encoding`; `quality` (1 to 100) applies to JPEG.
    pub fn encode(&self, encoding: ImageEncoding, quality: u8) -> Result<Image, ImageDecodeError> {
        let raw = self.to_rgb8()?;
        let data = match encoding {
            ImageEncoding::Rgb8 => raw.data.clone(),
            _ => codecs::encode(encoding, &raw, quality)?,
        };
        Ok(Image {
            width: self.width,
            height: self.height,
            timestamp_ns: self.timestamp_ns,
            encoding,
            data,
        })
    }
}

impl Image {
    /// An image file (PNG or JPEG, told by its first bytes) as a raw image, its size read
    /// from the file.
    pub fn from_file(file: &[u8]) -> Result<Image, ImageDecodeError> {
        let encoding = match file {
            [0x89, b'P', b'N', b'G', ..] => ImageEncoding::Png,
            [0xFF, 0xD8, ..] => ImageEncoding::Jpeg,
            _ => {
                return Err(ImageDecodeError::Codec {
                    encoding: ImageEncoding::Png,
                    message: "neither a PNG nor a JPEG file".into(),
                })
            }
        };
        let (width, height, data) = codecs::decode(encoding, file)?;
        Ok(Image {
            width,
            height,
            timestamp_ns: 0,
            encoding: ImageEncoding::Rgb8,
            data,
        })
    }

    /// This raw image scaled to `width` by `height` (nearest pixel): cheap, and exact when
    /// the size is already right. `None` for a compressed image or a zero size.
    pub fn resized(&self, width: u32, height: u32) -> Option<Image> {
        if self.encoding != ImageEncoding::Rgb8 || width == 0 || height == 0 {
            return None;
        }
        if (width, height) == (self.width, self.height) {
            return Some(self.clone());
        }
        let mut data = Vec::with_capacity(rgb8_len(width, height));
        for y in 0..height as u64 {
            let sy = (y * self.height as u64 / height as u64) as u32;
            for x in 0..width as u64 {
                let sx = (x * self.width as u64 / width as u64) as u32;
                data.extend_from_slice(&self.pixel(sx, sy)?);
            }
        }
        Some(Image {
            width,
            height,
            timestamp_ns: self.timestamp_ns,
            encoding: ImageEncoding::Rgb8,
            data,
        })
    }
}

fn rgb8_len(width: u32, height: u32) -> usize {
    width as usize * height as usize * 3
}

#[cfg(feature = "codecs")]
mod codecs {
    use super::{Image, ImageDecodeError, ImageEncoding};

    /// Frames larger than this many pixels are refused before decoding: a hostile header
    /// cannot make a reader allocate gigabytes.
    const MAX_PIXELS: u64 = 8192 * 8192;

    fn codec_error(encoding: ImageEncoding, e: impl std::fmt::Display) -> ImageDecodeError {
        ImageDecodeError::Codec {
            encoding,
            message: e.to_string(),
        }
    }

    fn format(encoding: ImageEncoding) -> image::ImageFormat {
        match encoding {
            ImageEncoding::Png => image::ImageFormat::Png,
            _ => image::ImageFormat::Jpeg,
        }
    }

    pub(super) fn decode(
        encoding: ImageEncoding,
        file: &[u8],
    ) -> Result<(u32, u32, Vec<u8>), ImageDecodeError> {
        let mut reader =
            image::ImageReader::with_format(std::io::Cursor::new(file), format(encoding));
        let mut limits = image::Limits::default();
        limits.max_alloc = Some(MAX_PIXELS * 4);
        reader.limits(limits);
        let decoded = reader.decode().map_err(|e| codec_error(encoding, e))?;
        let rgb = decoded.into_rgb8();
        Ok((rgb.width(), rgb.height(), rgb.into_raw()))
    }

    pub(super) fn encode(
        encoding: ImageEncoding,
        raw: &Image,
        quality: u8,
    ) -> Result<Vec<u8>, ImageDecodeError> {
        let mut out = Vec::new();
        let color = image::ExtendedColorType::Rgb8;
        match encoding {
            ImageEncoding::Jpeg => {
                let encoder = image::codecs::jpeg::JpegEncoder::new_with_quality(
                    &mut out,
                    quality.clamp(1, 100),
                );
                image::ImageEncoder::write_image(encoder, &raw.data, raw.width, raw.height, color)
            }
            _ => {
                let encoder = image::codecs::png::PngEncoder::new(&mut out);
                image::ImageEncoder::write_image(encoder, &raw.data, raw.width, raw.height, color)
            }
        }
        .map_err(|e| codec_error(encoding, e))?;
        Ok(out)
    }
}

#[cfg(not(feature = "codecs"))]
mod codecs {
    use super::{Image, ImageDecodeError, ImageEncoding};

    pub(super) fn decode(
        encoding: ImageEncoding,
        _file: &[u8],
    ) -> Result<(u32, u32, Vec<u8>), ImageDecodeError> {
        Err(ImageDecodeError::NoCodec(encoding))
    }

    pub(super) fn encode(
        encoding: ImageEncoding,
        _raw: &Image,
        _quality: u8,
    ) -> Result<Vec<u8>, ImageDecodeError> {
        Err(ImageDecodeError::NoCodec(encoding))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gradient(width: u32, height: u32) -> Image {
        let mut img = Image::new(width, height);
        for (i, p) in img.data.chunks_mut(3).enumerate() {
            p.copy_from_slice(&[(i * 7) as u8, (i * 3) as u8, 200]);
        }
        img.timestamp_ns = 42;
        img
    }

    #[test]
    fn image_round_trips_and_rejects_bad_frames() {
        let mut img = Image::new(3, 2);
        img.data[0] = 255;
        img.timestamp_ns = 9;
        let bytes = img.to_bytes();
        assert_eq!(&bytes[..4], b"M10I");
        assert_eq!(Image::from_bytes(&bytes).unwrap(), img);
        assert!(Image::from_bytes(&bytes[..10]).is_err());
        assert!(Image::from_bytes(&bytes[..bytes.len() - 1]).is_err());
        let mut unknown = bytes.clone();
        unknown[20] = 9;
        assert!(matches!(
            Image::from_bytes(&unknown),
            Err(ImageDecodeError::UnknownEncoding(9))
        ));
    }

    #[test]
    fn frame_layout_is_pinned() {
        let img = Image {
            width: 1,
            height: 1,
            timestamp_ns: 0x0102,
            encoding: ImageEncoding::Rgb8,
            data: vec![10, 20, 30],
        };
        assert_eq!(
            img.to_bytes(),
            [
                b'M', b'1', b'0', b'I', 1, 0, 0, 0, 1, 0, 0, 0, 2, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0,
                10, 20, 30
            ]
        );
    }

    #[test]
    fn pixel_is_none_outside_or_when_compressed() {
        let img = gradient(2, 2);
        assert_eq!(img.pixel(1, 1), Some([21, 9, 200]));
        assert_eq!(img.pixel(2, 0), None);
        let jpeg = Image {
            encoding: ImageEncoding::Jpeg,
            ..img
        };
        assert_eq!(jpeg.pixel(0, 0), None);
    }

    #[cfg(feature = "codecs")]
    #[test]
    fn png_is_lossless_and_jpeg_close() {
        let raw = gradient(16, 8);
        let png = raw.encode(ImageEncoding::Png, 0).unwrap();
        let back = Image::from_bytes(&png.to_bytes()).unwrap();
        assert_eq!(back.encoding, ImageEncoding::Png);
        assert_eq!(*back.to_rgb8().unwrap(), raw);
        let jpeg = raw.encode(ImageEncoding::Jpeg, 95).unwrap();
        let decoded = jpeg.to_rgb8().unwrap();
        assert_eq!(
            (decoded.width, decoded.height, decoded.timestamp_ns),
            (16, 8, 42)
        );
        let worst = decoded
            .data
            .iter()
            .zip(&raw.data)
            .map(|(a, b)| a.abs_diff(*b))
            .max()
            .unwrap();
        assert!(worst < 40, "jpeg differs by {worst}");
    }

    #[cfg(feature = "codecs")]
    #[test]
    fn image_files_are_read_with_their_own_size_and_resized() {
        let raw = gradient(6, 4);
        let png = raw.encode(ImageEncoding::Png, 0).unwrap();
        let mut back = Image::from_file(&png.data).unwrap();
        back.timestamp_ns = raw.timestamp_ns;
        assert_eq!(back, raw);
        assert!(Image::from_file(b"GIF89a").is_err());
        let half = raw.resized(3, 2).unwrap();
        assert_eq!((half.width, half.height, half.data.len()), (3, 2, 18));
        assert_eq!(half.pixel(1, 1), raw.pixel(2, 2));
        assert_eq!(raw.resized(6, 4).as_ref(), Some(&raw));
        assert!(png.resized(3, 2).is_none());
    }

    #[cfg(feature = "codecs")]
    #[test]
    fn a_compressed_frame_of_another_size_or_garbage_is_an_error() {
        let mut png = gradient(4, 4).encode(ImageEncoding::Png, 0).unwrap();
        png.width = 5;
        assert!(matches!(
            png.to_rgb8(),
            Err(ImageDecodeError::SizeMismatch { found_width: 4, .. })
        ));
        let garbage = Image {
            width: 4,
            height: 4,
            timestamp_ns: 0,
            encoding: ImageEncoding::Jpeg,
            data: vec![0xff, 0xd8, 1, 2, 3],
        };
        assert!(matches!(
            garbage.to_rgb8(),
            Err(ImageDecodeError::Codec { .. })
        ));
    }
}
