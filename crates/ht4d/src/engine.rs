// SPDX-License-Identifier: MIT OR Apache-2.0
//! The engine interface and the state both engines share.
//!
//! Engines differ only in how they vote and flatten (ht4d-reference §5–§6) and search peaks
//! (§8). Everything around that — the accumulator, the persistent `index` matrix, signal
//! retrieval and matching (§9–§10), assembling [`Results`] — lives in [`Core`].

use crate::accumulator::Accumulator;
use crate::config::Config;
use crate::mask::Masks;
use crate::matcher::Matcher;
use crate::result::{Diagnostics, FlatStats, Results, Source, Track};
use crate::signal::Retriever;
use crate::tables::Tables;
use crate::Point;

/// Most points accepted in one frame (the detector publishes at most 100). Bounds every Hough
/// count by `M · MAX_FRAME_POINTS < 2^22`, which the production engine's packed keys rely on.
pub const MAX_FRAME_POINTS: usize = 65_536;

/// A frame that cannot be inserted.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    /// A point lies outside the image (the reference would index out of bounds).
    #[error("point {index} at ({x}, {y}) is outside the {width}×{height} image")]
    PointOutsideImage {
        /// Position of the point in the frame.
        index: usize,
        /// Its x.
        x: i32,
        /// Its y.
        y: i32,
        /// Image width.
        width: u32,
        /// Image height.
        height: u32,
    },
    /// More than [`MAX_FRAME_POINTS`] points in one frame.
    #[error("frame has {count} points, more than the limit of {max}")]
    TooManyPoints {
        /// Points in the frame.
        count: usize,
        /// The limit.
        max: usize,
    },
}

/// A blinker tracker engine: feed frames, compute results once per frame.
pub trait Engine {
    /// The configuration.
    fn config(&self) -> &Config;
    /// Insert a frame's points (newest frame) in detector order. Rejects points outside the
    /// image; the accumulator is then unchanged.
    fn insert_frame(&mut self, points: &[Point]) -> Result<(), FrameError>;
    /// Insert `n` empty frames (the gap logic of [`TimingFeeder`](crate::TimingFeeder)).
    fn insert_empty_frames(&mut self, n: u64);
    /// Frames currently held (≤ M).
    fn accumulator_size(&self) -> usize;
    /// Run one result computation (`getResults`). With an empty accumulator the result holds no
    /// tracks. Call it exactly as often as the reference would: the cell index matrix is
    /// stateful (ht4d-reference §2).
    fn compute(&mut self) -> &Results;
    /// Bytes of tracker state, counted by the engine over every buffer it owns (capacities).
    fn state_bytes(&self) -> usize;
}

/// The [`Engine`] methods that only forward to the engine's `core: Core` field, written once
/// for both engines (use inside `impl Engine for …`).
macro_rules! forward_to_core {
    () => {
        fn config(&self) -> &$crate::Config {
            &self.core.config
        }

        fn insert_frame(&mut self, points: &[$crate::Point]) -> Result<(), $crate::FrameError> {
            self.core.insert_frame(points)
        }

        fn insert_empty_frames(&mut self, n: u64) {
            self.core.acc.push_empty(n);
        }

        fn accumulator_size(&self) -> usize {
            self.core.acc.len()
        }
    };
}
pub(crate) use forward_to_core;

/// State shared by both engines.
#[derive(Debug, Clone)]
pub(crate) struct Core {
    pub config: Config,
    pub tables: Tables,
    pub masks: Masks,
    pub acc: Accumulator,
    matcher: Matcher,
    retriever: Retriever,
    /// Best cell per pixel, written only at touched pixels, never cleared (stale reads).
    pub index: Vec<u8>,
    pub results: Results,
}

impl Core {
    pub fn new(config: Config) -> Self {
        let tables = Tables::new(&config);
        let masks = Masks::new(&config, &tables);
        let p = *config.params();
        Self {
            acc: Accumulator::new(p.accumulator_length),
            matcher: Matcher::new(config.sequences(), p.allowed_ber_per_seq),
            retriever: Retriever::default(),
            index: vec![0; config.width() * config.height()],
            results: Results::default(),
            tables,
            masks,
            config,
        }
    }

    pub fn insert_frame(&mut self, points: &[Point]) -> Result<(), FrameError> {
        if points.len() > MAX_FRAME_POINTS {
            return Err(FrameError::TooManyPoints {
                count: points.len(),
                max: MAX_FRAME_POINTS,
            });
        }
        let (w, h) = (
            self.config.params().image_width,
            self.config.params().image_height,
        );
        let inside = |c: i32, side: u32| u32::try_from(c).is_ok_and(|c| c < side);
        let outside = |p: &Point| !(inside(p.x, w) && inside(p.y, h));
        if let Some((index, p)) = points.iter().enumerate().find(|(_, p)| outside(p)) {
            return Err(FrameError::PointOutsideImage {
                index,
                x: p.x,
                y: p.y,
                width: w,
                height: h,
            });
        }
        self.acc.push(points);
        Ok(())
    }

    /// Results of a computation on an empty accumulator.
    pub fn finish_empty(&mut self) -> &Results {
        self.results.tracks.clear();
        self.results.diag = Diagnostics::default();
        &self.results
    }

    /// Assemble the results: visible points, then `peaks` (position, flattened value).
    // Casts: the origins are validated image points (0 ≤ x < w, 0 ≤ y < h).
    #[allow(clippy::cast_sign_loss)]
    pub fn finish(
        &mut self,
        expected_matches: usize,
        flat: Option<FlatStats>,
        peaks: &[(Point, u32)],
    ) -> &Results {
        let w = self.config.width();
        let rr = self.config.params().reasonable_radius;
        self.results.tracks.clear();
        self.results.diag = Diagnostics {
            acc_size: self.acc.len(),
            expected_matches,
            flat,
        };
        let visible = self
            .acc
            .frame(0)
            .iter()
            .map(|&p| (p, Source::Visible, None));
        let hough = peaks.iter().map(|&(p, v)| (p, Source::Hough, Some(v)));
        for (o, source, peak_value) in visible.chain(hough) {
            let index = self.index[o.y as usize * w + o.x as usize];
            let r = self
                .retriever
                .retrieve(&self.acc, &self.tables, rr, o, index);
            self.results.tracks.push(Track {
                x: o.x,
                y: o.y,
                id: self.matcher.find(&r.signal),
                source,
                signal: r.signal,
                yaw: r.yaw,
                pitch: r.pitch,
                all_culled: r.all_culled,
                index,
                peak_value,
            });
        }
        &self.results
    }

    /// Bytes held by the shared state (capacities of every owned buffer).
    pub fn heap_bytes(&self) -> usize {
        let sequences = self.config.sequences();
        self.masks.heap_bytes()
            + self.tables.heap_bytes()
            + self.matcher.heap_bytes()
            + self.acc.heap_bytes()
            + self.retriever.heap_bytes()
            + self.index.capacity()
            + self.results.tracks.capacity() * size_of::<Track>()
            + sequences.iter().map(Vec::capacity).sum::<usize>()
            + size_of_val(sequences)
    }
}

/// Zero `values` on the (2r+1)² square around `(x, y)`, clipped to the `w`×`h` image.
// Casts: x0, y0 are clamped to ≥ 0 and x1, y1 checked ≥ them before conversion; all are below an
// image side ≤ 2^14, which fits every integer type used.
#[allow(
    clippy::cast_possible_truncation,
    clippy::cast_sign_loss,
    clippy::cast_possible_wrap
)]
pub(crate) fn zero_square(values: &mut [u32], w: usize, h: usize, x: i32, y: i32, r: u32) {
    let r = i64::from(r);
    let (x, y) = (i64::from(x), i64::from(y));
    let x0 = (x - r).max(0) as usize;
    let x1 = (x + r).min(w as i64 - 1);
    let y0 = (y - r).max(0) as usize;
    let y1 = (y + r).min(h as i64 - 1);
    if x1 < x0 as i64 || y1 < y0 as i64 {
        return;
    }
    for yy in y0..=y1 as usize {
        values[yy * w + x0..=yy * w + x1 as usize].fill(0);
    }
}
