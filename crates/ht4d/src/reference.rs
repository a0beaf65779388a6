// SPDX-License-Identifier: MIT OR Apache-2.0
//! The reference engine: a literal transcription of ht4d-reference §5–§8.
//!
//! It keeps the dense Hough space in upstream's layout (`P·Y` layers of `W·H` `u32` counters,
//! 370 MB for the FPGA configuration), the per-pixel `maxima`/`touched` matrices, and walks the
//! whole image for clearing and every peak-search round. It is slow on purpose: it is the oracle
//! the production [`Tracker`](crate::Tracker) is tested against, and its cost is comparable to
//! upstream's.

use crate::config::Config;
use crate::engine::{forward_to_core, zero_square, Core, Engine};
use crate::result::{FlatStats, Results};
use crate::Point;

/// The dense reference engine.
#[derive(Debug, Clone)]
pub struct ReferenceEngine {
    core: Core,
    /// `hough[z·W·H + y·W + x]`.
    hough: Vec<u32>,
    maxima: Vec<u32>,
    touched: Vec<bool>,
    peaks: Vec<(Point, u32)>,
}

impl ReferenceEngine {
    /// Build the engine (resolution set, accumulator empty, as blink_processor leaves it).
    pub fn new(config: Config) -> Self {
        let pixels = config.width() * config.height();
        let cells = config.cells();
        Self {
            hough: vec![0; pixels * cells],
            maxima: vec![0; pixels],
            touched: vec![false; pixels],
            peaks: Vec::new(),
            core: Core::new(config),
        }
    }

    /// §6: zero the counters of touched pixels (equivalent to an empty Hough space).
    fn clear(&mut self) {
        let pixels = self.maxima.len();
        for pix in 0..pixels {
            if self.touched[pix] {
                for z in 0..self.core.config.cells() {
                    self.hough[z * pixels + pix] = 0;
                }
                self.maxima[pix] = 0;
                self.touched[pix] = false;
            }
        }
    }

    /// §5: every point of age t votes with mask layer t.
    // Casts: image sides ≤ 2^14 fit i32 and pixel indices are computed from in-image
    // (non-negative) points.
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_possible_wrap
    )]
    fn vote(&mut self) {
        let (w, h) = (
            self.core.config.width() as i32,
            self.core.config.height() as i32,
        );
        let pixels = self.maxima.len();
        for (t, frame) in self.core.acc.frames().enumerate() {
            for p in frame {
                for e in self.core.masks.layer(t) {
                    let (x, y) = (p.x + i32::from(e.dx), p.y + i32::from(e.dy));
                    if x < 0 || y < 0 || x >= w || y >= h {
                        continue;
                    }
                    let pix = (y * w + x) as usize;
                    self.hough[usize::from(e.z) * pixels + pix] += 1;
                    self.touched[pix] = true;
                }
            }
        }
    }

    /// §6: per touched pixel, the first strictly greatest cell.
    // Casts: cell indices z < cells ≤ 256 fit u8.
    #[allow(clippy::cast_possible_truncation)]
    fn flatten(&mut self) -> FlatStats {
        let pixels = self.maxima.len();
        let mut stats = FlatStats::new();
        for pix in 0..pixels {
            if !self.touched[pix] {
                continue;
            }
            let (mut best, mut best_z) = (0u32, 0u8);
            for z in 0..self.core.config.cells() {
                let v = self.hough[z * pixels + pix];
                if v > best {
                    best = v;
                    best_z = z as u8;
                }
            }
            self.maxima[pix] = best;
            self.core.index[pix] = best_z;
            stats.add(pix as u64, best, best_z);
        }
        stats
    }

    /// §8: greedy peak search over touched pixels.
    // Casts: pixel indices < w·h ≤ 2^28, so x, y < 2^14 fit i32.
    #[allow(clippy::cast_possible_truncation, clippy::cast_possible_wrap)]
    fn search_peaks(&mut self, expected_matches: usize) {
        let (w, h) = (self.core.config.width(), self.core.config.height());
        let r = self.core.config.params().nullify_radius;
        let thresh = self.core.config.hough_thresh();
        self.peaks.clear();
        let mut pos = 0usize;
        for _ in 0..expected_matches {
            let (mut best, mut found) = (0u32, false);
            for pix in 0..self.maxima.len() {
                if self.touched[pix] && self.maxima[pix] > best {
                    best = self.maxima[pix];
                    pos = pix;
                    found = true;
                }
            }
            if self.maxima[pos] < thresh {
                break;
            }
            let p = Point {
                x: (pos % w) as i32,
                y: (pos / w) as i32,
            };
            zero_square(&mut self.maxima, w, h, p.x, p.y, r);
            if found {
                self.peaks.push((p, best));
            }
        }
    }
}

impl Engine for ReferenceEngine {
    forward_to_core!();

    fn compute(&mut self) -> &Results {
        if self.core.acc.is_empty() {
            return self.core.finish_empty();
        }
        let expected_matches = self.core.acc.expected_matches();
        self.clear();
        self.vote();
        let stats = self.flatten();
        let (w, h) = (self.core.config.width(), self.core.config.height());
        let r = self.core.config.params().nullify_radius;
        for p in self.core.acc.frame(0) {
            zero_square(&mut self.maxima, w, h, p.x, p.y, r);
        }
        self.search_peaks(expected_matches);
        self.core.finish(expected_matches, Some(stats), &self.peaks)
    }

    fn state_bytes(&self) -> usize {
        self.core.heap_bytes()
            + self.hough.capacity() * 4
            + self.maxima.capacity() * 4
            + self.touched.capacity()
            + self.peaks.capacity() * size_of::<(Point, u32)>()
    }
}
