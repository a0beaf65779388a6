// SPDX-License-Identifier: MIT OR Apache-2.0
//! The detector: raster scan, ring tests, peak selection, sun clustering and filtering,
//! bit-exact to the CPU reference (fast-reference §3–7).
//!
//! Speed comes from three shortcuts that do not change the output (the naive oracle in
//! `crate::naive` checks that on random images):
//! * dark runs of a row (the common case: UV background) are skipped whole: 32-pixel chunks by
//!   their vectorised maximum, or, on targets without SIMD, machine words by a SWAR test;
//! * a centre closer than 3 px to the border can produce nothing (its radius-3 ring leaves the
//!   image, and so does its radius-4 ring, which also rules out a sun pixel), and one at exactly
//!   3 px can only be a radius-3 marker, so ring samples need no bounds checks;
//! * the per-pixel check marks are cleared by undoing the previous frame's marks instead of
//!   clearing the whole image.

use crate::config::DetectorConfig;
use crate::pattern::{flat, INTERIOR, RING3, RING4};
use crate::ring;
use crate::sun::SunClusters;
use crate::swar::AnyAbove;

/// Skip granularity of the SIMD scan.
const CHUNK: usize = 32;
/// Skip granularity of the SWAR scan (per-chunk overhead dominates smaller chunks on armv7).
const SWAR_CHUNK: usize = 64;

/// Which scan a target uses.
struct Scan;

impl Scan {
    /// The lean variant (SWAR scan, min/max rings for sun candidates) for targets without an
    /// enabled SIMD unit, where the byte-wise maximum and the ordered ring walk compile poorly.
    const NATIVE_SWAR: bool = !cfg!(any(
        target_arch = "x86_64",
        target_arch = "aarch64",
        target_feature = "neon"
    ));
}

/// An image position.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Point {
    /// Column.
    pub x: u16,
    /// Row.
    pub y: u16,
}

/// The detector's output for one frame.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Detections {
    /// Markers in detection order, after the sun filter.
    pub points: Vec<Point>,
    /// Sun points in cluster creation order.
    pub sun_points: Vec<Point>,
    /// Whether `detector.cpp` would publish the frame (at most `max_markers` markers).
    pub published: bool,
    /// Markers before the sun filter (every peak found, in detection order).
    pub raw_markers: Vec<Point>,
}

/// Errors of the detector.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DetectError {
    /// The image dimensions are zero or too large for 16-bit coordinates.
    #[error("image size {width}x{height} is not within 1..=65535 in both directions")]
    BadDimensions {
        /// Width requested.
        width: usize,
        /// Height requested.
        height: usize,
    },
    /// The pixel buffer does not hold `width * height` bytes.
    #[error("image buffer of {len} bytes does not match {width}x{height}")]
    ImageSize {
        /// Bytes given.
        len: usize,
        /// Expected width.
        width: usize,
        /// Expected height.
        height: usize,
    },
    /// The mask does not hold `width * height` bytes.
    #[error("mask of {len} bytes does not match {width}x{height}")]
    MaskSize {
        /// Bytes given.
        len: usize,
        /// Expected width.
        width: usize,
        /// Expected height.
        height: usize,
    },
}

/// A FAST-like detector for images of one size, reusing its buffers across frames.
#[derive(Debug, Clone)]
pub struct Detector {
    config: DetectorConfig,
    width: usize,
    height: usize,
    ring3: [isize; 16],
    ring4: [isize; 24],
    interior: [isize; 23],
    check: Vec<bool>,
    marked: Vec<usize>,
    sun: SunClusters,
}

impl Detector {
    /// A detector for `width` × `height` 8-bit images.
    pub fn new(config: DetectorConfig, width: usize, height: usize) -> Result<Self, DetectError> {
        let ok = |v: usize| (1..=usize::from(u16::MAX)).contains(&v);
        if !ok(width) || !ok(height) {
            return Err(DetectError::BadDimensions { width, height });
        }
        Ok(Self {
            config,
            width,
            height,
            ring3: flat(&RING3, width),
            ring4: flat(&RING4, width),
            interior: flat(&INTERIOR, width),
            check: vec![false; width * height],
            marked: Vec::new(),
            sun: SunClusters::default(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &DetectorConfig {
        &self.config
    }

    /// Change the thresholds (takes effect with the next frame, as on the FPGA).
    pub fn set_config(&mut self, config: DetectorConfig) {
        self.config = config;
    }

    /// Detect markers and sun points. `mask`, if given, has one byte per pixel; 0 excludes the
    /// pixel as a centre (ring and interior samples ignore the mask, as upstream).
    pub fn detect(&mut self, image: &[u8], mask: Option<&[u8]>) -> Result<Detections, DetectError> {
        let mut out = Detections::default();
        self.detect_into(image, mask, &mut out)?;
        Ok(out)
    }

    /// [`Detector::detect`] into a reused output.
    pub fn detect_into(
        &mut self,
        image: &[u8],
        mask: Option<&[u8]>,
        out: &mut Detections,
    ) -> Result<(), DetectError> {
        self.detect_with::<{ Scan::NATIVE_SWAR }>(image, mask, out)
    }

    /// [`Detector::detect_into`] with an explicit scan variant (tests compare both).
    pub(crate) fn detect_with<const SWAR: bool>(
        &mut self,
        image: &[u8],
        mask: Option<&[u8]>,
        out: &mut Detections,
    ) -> Result<(), DetectError> {
        let (width, height) = (self.width, self.height);
        if image.len() != width * height {
            return Err(DetectError::ImageSize {
                len: image.len(),
                width,
                height,
            });
        }
        if let Some(m) = mask.filter(|m| m.len() != width * height) {
            return Err(DetectError::MaskSize {
                len: m.len(),
                width,
                height,
            });
        }
        for &k in &self.marked {
            self.check[k] = false;
        }
        self.marked.clear();
        self.sun.clear();
        out.points.clear();
        out.raw_markers.clear();
        out.sun_points.clear();

        self.scan::<SWAR>(image, mask, out);
        self.sun.points_into(&mut out.sun_points);
        crate::sun::filter_markers(&out.raw_markers, &out.sun_points, &mut out.points);
        out.published = out.points.len() <= self.config.max_markers;
        Ok(())
    }

    /// Visit every pixel above the threshold in raster order, skipping dark runs: 32-pixel
    /// chunks by their maximum (vectorised where the target has SIMD), or machine words with the
    /// SWAR test of [`crate::swar`] (targets without SIMD, e.g. armv7 without NEON). Both visit
    /// exactly the same pixels; the tests run both.
    fn scan<const SWAR: bool>(&mut self, image: &[u8], mask: Option<&[u8]>, out: &mut Detections) {
        let t = self.config.threshold;
        let bright = AnyAbove::new(t);
        let step = if SWAR { SWAR_CHUNK } else { CHUNK };
        for j in 0..self.height {
            let row = &image[j * self.width..(j + 1) * self.width];
            for (c, chunk) in row.chunks(step).enumerate() {
                let skip = if SWAR {
                    !bright.any(chunk)
                } else {
                    chunk.iter().fold(0u8, |a, &b| a.max(b)) <= t
                };
                if skip {
                    continue;
                }
                for (k, &v) in chunk.iter().enumerate() {
                    if v > t {
                        self.pixel::<SWAR>(image, mask, c * step + k, j, out);
                    }
                }
            }
        }
    }

    /// Examine the centre (i, j), known to be above the threshold.
    // Coordinates fit u16: the dimensions are checked in new() (at most 1023 × 1023).
    #[allow(clippy::cast_possible_truncation)]
    fn pixel<const SWAR: bool>(
        &mut self,
        image: &[u8],
        mask: Option<&[u8]>,
        i: usize,
        j: usize,
        out: &mut Detections,
    ) {
        let idx = j * self.width + i;
        if mask.is_some_and(|m| m[idx] == 0) || self.check[idx] {
            return;
        }
        let border = i.min(self.width - 1 - i).min(j).min(self.height - 1 - j);
        if border < 3 {
            return;
        }
        let v = i32::from(image[idx]);
        let diff = i32::from(self.config.threshold_diff);
        let sun_candidate = v > i32::from(self.config.threshold_sun);
        let (accepted, sun_pixel) = if sun_candidate && SWAR {
            self.rings_of_sun_candidate(image, idx, v, diff, border)
        } else {
            // The reference's ordered walk with its early exits.
            let mut sun = sun_candidate;
            let (mut accepted, _) = ring(image, idx, v, &self.ring3, diff, &mut sun);
            let mut sun_count = 0;
            if !accepted && border >= 4 {
                (accepted, sun_count) = ring(image, idx, v, &self.ring4, diff, &mut sun);
            }
            (accepted, !accepted && sun && sun_count == RING4.len())
        };
        // Coordinates fit u16 (dimensions checked in new()); they are built from (i, j) rather
        // than from the flat index because the Cortex-A9 has no hardware divider.
        if accepted {
            let (dx, dy) = INTERIOR[self.mark_interior(image, idx)];
            let at = |c: usize, d: i32| c.wrapping_add_signed(d as isize) as u16;
            out.raw_markers.push(Point {
                x: at(i, dx),
                y: at(j, dy),
            });
        } else if sun_pixel {
            self.sun.add(Point {
                x: i as u16,
                y: j as u16,
            });
        }
    }

    /// Ring outcomes (accepted, sun pixel) of a sun candidate, from ring minima and maxima
    /// ([`crate::ring`] explains why this equals the reference's ordered walk).
    fn rings_of_sun_candidate(
        &self,
        image: &[u8],
        idx: usize,
        v: i32,
        diff: i32,
        border: usize,
    ) -> (bool, bool) {
        let Some((lo3, hi3)) = ring::ring3(image, idx, self.width) else {
            return (false, false);
        };
        if v - i32::from(hi3) >= diff {
            return (true, false);
        }
        if border < 4 {
            return (false, false);
        }
        let sun = v - i32::from(lo3) < diff;
        let Some((lo4, hi4)) = ring::ring4(image, idx, self.width) else {
            return (false, false);
        };
        let accepted = v - i32::from(hi4) >= diff;
        (accepted, !accepted && sun && v - i32::from(lo4) < diff)
    }

    /// Pick the brightest unmarked interior pixel (first wins ties) and mark the unmarked ones.
    /// Returns the peak's position in [`INTERIOR`].
    fn mark_interior(&mut self, image: &[u8], idx: usize) -> usize {
        // The centre (INTERIOR[0]) is unmarked and above the threshold, so it is the fallback.
        let (mut best, mut peak) = (0u8, 0);
        for (n, &o) in self.interior.iter().enumerate() {
            // A ring-accepted centre is >= 3 px from every border, and the interior spans
            // dx -3..=3, dy 0..=3, so every interior sample is inside the image.
            let k = idx.wrapping_add_signed(o);
            if !self.check[k] {
                if image[k] > best {
                    best = image[k];
                    peak = n;
                }
                self.check[k] = true;
                self.marked.push(k);
            }
        }
        peak
    }
}

/// One ring test (fast-reference §4.5). Returns (accepted, sun_count); updates `sun`.
#[inline(always)]
fn ring<const N: usize>(
    image: &[u8],
    idx: usize,
    v: i32,
    offsets: &[isize; N],
    diff: i32,
    sun: &mut bool,
) -> (bool, usize) {
    let mut accepted = true;
    let mut sun_count = 0;
    for &o in offsets {
        let d = v - i32::from(image[idx.wrapping_add_signed(o)]);
        if d < diff {
            accepted = false;
            if !*sun {
                break;
            }
            sun_count += 1;
        } else {
            *sun = false;
        }
    }
    (accepted, sun_count)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn blank(w: usize, h: usize, bg: u8) -> Vec<u8> {
        vec![bg; w * h]
    }

    #[test]
    fn single_bright_pixel_is_a_marker() {
        let (w, h) = (40, 30);
        let mut img = blank(w, h, 10);
        img[15 * w + 20] = 255;
        let mut d = Detector::new(DetectorConfig::default(), w, h).unwrap();
        let out = d.detect(&img, None).unwrap();
        assert_eq!(out.points, vec![Point { x: 20, y: 15 }]);
        assert!(out.sun_points.is_empty());
        assert!(out.published);
        // The same frame again gives the same answer (check marks are cleared between frames).
        assert_eq!(d.detect(&img, None).unwrap(), out);
    }

    #[test]
    fn centres_near_the_border_are_ignored() {
        let (w, h) = (20, 20);
        let mut d = Detector::new(DetectorConfig::default(), w, h).unwrap();
        for (x, y, found) in [
            (2, 10, false),
            (3, 10, true),
            (16, 10, true),
            (17, 10, false),
        ] {
            let mut img = blank(w, h, 0);
            img[y * w + x] = 250;
            let out = d.detect(&img, None).unwrap();
            assert_eq!(out.points.len(), usize::from(found), "({x}, {y})");
        }
    }

    #[test]
    fn mask_excludes_centres_only() {
        let (w, h) = (20, 20);
        let mut img = blank(w, h, 0);
        img[10 * w + 10] = 250;
        let mut mask = vec![1u8; w * h];
        mask[10 * w + 10] = 0;
        let mut d = Detector::new(DetectorConfig::default(), w, h).unwrap();
        assert!(d.detect(&img, Some(&mask)).unwrap().points.is_empty());
        mask[10 * w + 10] = 7;
        assert_eq!(d.detect(&img, Some(&mask)).unwrap().points.len(), 1);
    }

    #[test]
    fn too_many_markers_are_not_published() {
        let (w, h) = (200, 100);
        let mut img = blank(w, h, 0);
        for k in 0..101 {
            img[(10 + (k / 20) * 10) * w + 10 + (k % 20) * 9] = 250;
        }
        let mut d = Detector::new(DetectorConfig::default(), w, h).unwrap();
        let out = d.detect(&img, None).unwrap();
        assert_eq!(out.points.len(), 101);
        assert!(!out.published);
    }

    #[test]
    fn size_errors() {
        let cfg = DetectorConfig::default();
        assert_eq!(
            Detector::new(cfg, 0, 5).unwrap_err(),
            DetectError::BadDimensions {
                width: 0,
                height: 5
            }
        );
        assert!(Detector::new(cfg, 70_000, 5).is_err());
        let mut d = Detector::new(cfg, 10, 10).unwrap();
        assert_eq!(
            d.detect(&[0; 99], None).unwrap_err(),
            DetectError::ImageSize {
                len: 99,
                width: 10,
                height: 10
            }
        );
        assert_eq!(
            d.detect(&[0; 100], Some(&[1; 3])).unwrap_err(),
            DetectError::MaskSize {
                len: 3,
                width: 10,
                height: 10
            }
        );
    }

    #[test]
    fn tiny_images_do_not_panic() {
        let mut d = Detector::new(DetectorConfig::from_threshold(0), 1, 1).unwrap();
        assert!(d.detect(&[255], None).unwrap().points.is_empty());
        let mut d = Detector::new(DetectorConfig::from_threshold(0), 7, 7).unwrap();
        let mut img = vec![0; 49];
        img[24] = 255;
        assert_eq!(
            d.detect(&img, None).unwrap().points,
            vec![Point { x: 3, y: 3 }]
        );
    }
}
