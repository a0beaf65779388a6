// SPDX-License-Identifier: MIT OR Apache-2.0
//! The camera frame as the FPGA sees it: 752×480 mono8 (the MT9V034 of the UVDAR camera).

use std::path::{Path, PathBuf};

/// Frame width in pixels (the geometry is defined once, in `fpga_regs::map`).
pub const WIDTH: usize = fpga_regs::map::FRAME_WIDTH;
/// Frame height in pixels.
pub const HEIGHT: usize = fpga_regs::map::FRAME_HEIGHT;
/// Bytes per frame (one byte per pixel).
pub const FRAME_BYTES: usize = fpga_regs::map::FRAME_BYTES;

/// Errors of building or loading a frame.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    /// A pixel buffer of the wrong size.
    #[error("frame buffer holds {len} bytes, expected {expected} (752×480 mono8)")]
    WrongLength {
        /// Bytes given.
        len: usize,
        /// Bytes expected.
        expected: usize,
    },
    /// An image file that could not be opened or decoded.
    #[error("cannot decode image {path}")]
    Decode {
        /// The file.
        path: PathBuf,
        /// The decoder's error.
        #[source]
        source: image::ImageError,
    },
    /// An image that is not 8-bit grey.
    #[error("image {path} is {color}, expected 8-bit grey")]
    NotGrey8 {
        /// The file.
        path: PathBuf,
        /// Its colour type as the decoder names it.
        color: String,
    },
    /// An image of the wrong size.
    #[error("image {path} is {width}×{height}, expected 752×480")]
    WrongSize {
        /// The file.
        path: PathBuf,
        /// Its width.
        width: u32,
        /// Its height.
        height: u32,
    },
}

/// One 752×480 mono8 frame, row-major.
#[derive(Clone, PartialEq, Eq)]
pub struct Frame {
    pixels: Vec<u8>,
}

impl std::fmt::Debug for Frame {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // 360 960 bytes of pixels help nobody in a debug print.
        f.debug_struct("Frame")
            .field("len", &self.pixels.len())
            .finish()
    }
}

impl Frame {
    /// A frame from a row-major pixel buffer of exactly [`FRAME_BYTES`] bytes.
    pub fn new(pixels: Vec<u8>) -> Result<Self, FrameError> {
        if pixels.len() != FRAME_BYTES {
            return Err(FrameError::WrongLength {
                len: pixels.len(),
                expected: FRAME_BYTES,
            });
        }
        Ok(Self { pixels })
    }

    /// An all-black frame.
    pub fn black() -> Self {
        Self {
            pixels: vec![0; FRAME_BYTES],
        }
    }

    /// Load an 8-bit grey 752×480 PNG.
    pub fn load_png(path: &Path) -> Result<Self, FrameError> {
        let img = image::open(path).map_err(|source| FrameError::Decode {
            path: path.to_owned(),
            source,
        })?;
        let image::DynamicImage::ImageLuma8(grey) = img else {
            return Err(FrameError::NotGrey8 {
                path: path.to_owned(),
                color: format!("{:?}", img.color()),
            });
        };
        let (width, height) = grey.dimensions();
        if width as usize != WIDTH || height as usize != HEIGHT {
            return Err(FrameError::WrongSize {
                path: path.to_owned(),
                width,
                height,
            });
        }
        Self::new(grey.into_raw())
    }

    /// The pixels, row-major.
    pub fn pixels(&self) -> &[u8] {
        &self.pixels
    }

    /// Pixel (x, y); `x < WIDTH`, `y < HEIGHT`.
    pub fn at(&self, x: usize, y: usize) -> u8 {
        self.pixels[y * WIDTH + x]
    }

    /// Consume the frame into its pixel buffer.
    pub fn into_pixels(self) -> Vec<u8> {
        self.pixels
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn size_is_checked() {
        assert!(matches!(
            Frame::new(vec![0; 10]),
            Err(FrameError::WrongLength { len: 10, .. })
        ));
        let f = Frame::new(vec![7; FRAME_BYTES]).unwrap();
        assert_eq!(f.at(751, 479), 7);
    }

    #[test]
    fn png_errors_are_typed() {
        let dir = std::env::temp_dir().join(format!("twin-frame-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let rgb = dir.join("rgb.png");
        image::RgbImage::new(752, 480).save(&rgb).unwrap();
        assert!(matches!(
            Frame::load_png(&rgb),
            Err(FrameError::NotGrey8 { .. })
        ));
        let small = dir.join("small.png");
        image::GrayImage::new(10, 10).save(&small).unwrap();
        assert!(matches!(
            Frame::load_png(&small),
            Err(FrameError::WrongSize { width: 10, .. })
        ));
        let good = dir.join("good.png");
        image::GrayImage::from_pixel(752, 480, image::Luma([9]))
            .save(&good)
            .unwrap();
        assert_eq!(Frame::load_png(&good).unwrap().at(3, 4), 9);
        assert!(matches!(
            Frame::load_png(&dir.join("missing.png")),
            Err(FrameError::Decode { .. })
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
