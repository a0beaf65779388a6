// SPDX-License-Identifier: MIT OR Apache-2.0
//! The production engine: exact reference outputs without the image-sized Hough space.
//!
//! What the reference computes from its 4D space is, per touched pixel, the maximum over the
//! `P·Y` cells and the first cell reaching it (§6); everything after flattening reads only those
//! two matrices. So this engine builds the Hough space **one image row at a time**:
//!
//! - The votes landing on row `y` come from the (frame, point) pairs whose mask layer reaches
//!   `y`; each mask is stored row by row, so a pair contributes one contiguous run of
//!   pre-encoded offsets (`(dx + c) << shift | z`) to the row.
//! - Each counter is a *key* `(v << shift) | (zmask − z)`: the vote count `v` above the bits
//!   that rank its cell `z`, smaller `z` ranking higher. The maximum key of a pixel is then
//!   exactly the reference's flattening result ("first strictly greater" over z = the largest
//!   count, ties to the smallest z), kept up to date with one `max` per vote instead of a scan of
//!   256 cells per pixel. Voting is branch-free: `key = max(key, B | rank) + (1 << shift)`.
//! - The row's keys (`W · 2^shift` `u32`, a 1 MiB power-of-two array when they fit, so the
//!   hot loop masks instead of bounds-checking) are never cleared: each row gets a fresh
//!   *epoch* `B = e << shift`; any key below `B` is stale and counts as 0. Between rows
//!   `e` grows by one more than the largest possible count.
//! - Only pixels reaching `hough_thresh` can become peaks (§8), so they are kept as a
//!   raster-ordered candidate list; nullification and the greedy search work on that list.
//!
//! That row engine runs when flattening statistics are asked for (they need every touched
//! pixel) or when a computation has more voters than the lazy path's byte counters hold (255).
//! Otherwise the engine takes the lazy path of [`crate::lazy`]: exact values only at the peak
//! candidates found by block bounds, at the newest frame's points, and at the pixels that stop
//! being touched (whose index the reference freezes). Both give identical results.
//!
//! State for the FPGA configuration is about 6.2 MiB (the lazy path's precomputed tables, its
//! ring of bitmaps and binned voters, the index matrix, and the row engine's 1 MiB of keys once
//! it has run), measured by `tests/alloc.rs`; nothing is allocated per frame once the buffers have grown.

use crate::config::Config;
use crate::engine::{forward_to_core, Core, Engine};
use crate::lazy::{Candidate, Lazy};
use crate::mask::Extent;
use crate::result::{FlatStats, Results};
use crate::slots::Slots;
use crate::Point;

/// A (frame, point) pair whose mask layer reaches rows `y0..=y1`.
#[derive(Debug, Clone, Copy)]
struct Pair {
    y0: i32,
    y1: i32,
    t: u32,
    p: Point,
}

/// The production tracker used by the daemon.
#[derive(Debug, Clone)]
pub struct Tracker {
    core: Core,
    /// Row-major encoded masks: `offs[row_start[t][dy + c] .. row_start[t][dy + c + 1]]`.
    offs: Vec<u32>,
    row_start: Vec<u32>,
    shift: u32,
    /// Per (pixel of the current row, cell): the vote key.
    counts: Vec<u32>,
    /// Per pixel of the current row: the maximum key.
    row_key: Vec<u32>,
    /// Epoch of the current row (in counts, before the shift).
    epoch: u32,
    pairs: Vec<Pair>,
    active: Vec<Pair>,
    cands: Vec<Candidate>,
    /// Scratch of the peak search: the newest points and the peaks so far (their squares
    /// are suppressed), weak-block candidates just evaluated, and the merge's tail.
    suppressors: Vec<Point>,
    fresh: Vec<Candidate>,
    merged: Vec<Candidate>,
    peaks: Vec<(Point, u32)>,
    flat_stats: bool,
    lazy: Lazy,
}

impl Tracker {
    /// Build the tracker (resolution set, accumulator empty, as blink_processor leaves it).
    // Casts: mask center ≤ 1023, dx + center ≥ 0 within the mask, table lengths < M × mask width²
    // < 2^27.
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_possible_wrap
    )]
    pub fn new(config: Config) -> Self {
        let core = Core::new(config);
        let shift = core.config.cells().next_power_of_two().trailing_zeros();
        let c = core.tables.center as i32;
        let rows = core.tables.mask_width;
        let mut offs = Vec::with_capacity(core.masks.total_entries());
        let mut row_start = Vec::with_capacity(core.masks.len() * (rows + 1));
        for t in 0..core.masks.len() {
            let layer = core.masks.layer(t);
            // Entries are sorted by (dy, dx, z): each mask row is a contiguous, dx-sorted run.
            let mut e = layer.iter().peekable();
            for dy in -c..=c {
                row_start.push(offs.len() as u32);
                while let Some(m) = e.next_if(|m| i32::from(m.dy) == dy) {
                    offs.push(((i32::from(m.dx) + c) as u32) << shift | u32::from(m.z));
                }
            }
            row_start.push(offs.len() as u32);
        }
        Self {
            offs,
            row_start,
            shift,
            // The row engine's keys are allocated when it first runs (the lazy path needs none).
            counts: Vec::new(),
            row_key: Vec::new(),
            epoch: 0,
            pairs: Vec::new(),
            active: Vec::new(),
            cands: Vec::new(),
            suppressors: Vec::new(),
            fresh: Vec::new(),
            merged: Vec::new(),
            peaks: Vec::new(),
            flat_stats: false,
            lazy: Lazy::new(&core),
            core,
        }
    }

    /// Whether [`compute`](Engine::compute) also reports [`FlatStats`](crate::FlatStats)
    /// (touched pixels, maxima sum/max and the flattening hash). They are diagnostics only and
    /// cost about as much as the rest of the flattening, so they are off by default.
    pub fn set_flat_stats(&mut self, on: bool) {
        self.flat_stats = on;
    }

    /// The encoded mask run of layer `t`, row offset `dy`.
    // Casts: dy + center ≥ 0 is a mask row (< 1023); frame t < M ≤ 64.
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_possible_wrap
    )]
    fn run(&self, t: usize, dy: i32) -> (usize, usize) {
        let rows = self.core.tables.mask_width;
        let k = t * (rows + 1) + (dy + self.core.tables.center as i32) as usize;
        (self.row_start[k] as usize, self.row_start[k + 1] as usize)
    }

    /// Collect the voting pairs (layer 0 is empty: the newest frame never votes), sorted by
    /// first row. Returns the largest possible count of one cell.
    // Casts: frame ages t < M ≤ 64; image height ≤ 2^14 fits i32.
    #[allow(clippy::cast_possible_truncation, clippy::cast_possible_wrap)]
    fn collect_pairs(&mut self) -> u32 {
        let h = self.core.config.height() as i32;
        self.pairs.clear();
        for (t, frame) in self.core.acc.frames().enumerate() {
            let Some(ext) = self.core.masks.extent(t) else {
                continue;
            };
            for &p in frame {
                let (y0, y1) = ((p.y + ext.dy0).max(0), (p.y + ext.dy1).min(h - 1));
                if y0 <= y1 {
                    self.pairs.push(Pair {
                        y0,
                        y1,
                        t: t as u32,
                        p,
                    });
                }
            }
        }
        self.pairs.sort_unstable_by_key(|q| q.y0);
        u32::try_from(self.pairs.len()).unwrap_or(u32::MAX)
    }

    /// Vote and flatten every row; fills the index matrix, the candidates and the stats.
    // Casts: image sides ≤ 2^14 fit i32, pixel indices < 2^28 fit u32, cell indices z < 256 fit
    // u8; rows and columns are in-image (non-negative) when they index.
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_possible_wrap
    )]
    fn vote_and_flatten(&mut self, stats: &mut Option<FlatStats>) {
        let max_count = self.collect_pairs();
        if self.counts.is_empty() {
            let w = self.core.config.width();
            self.counts = vec![0; (w << self.shift).max(FIXED_COUNTS)];
            self.row_key = vec![0; w.max(FIXED_ROW)];
        }
        let (w, h) = (
            self.core.config.width() as i32,
            self.core.config.height() as i32,
        );
        let thresh = self.core.config.hough_thresh();
        let (shift, c) = (self.shift, self.core.tables.center as i32);
        let zmask = (1u32 << shift) - 1;
        // Counts are bounded by the points held (≤ M · MAX_FRAME_POINTS < 2^22), so a key
        // `(epoch + count) << shift` fits in 32 bits whenever `epoch + step ≤ max_epoch`.
        let step = max_count.saturating_add(1);
        let max_epoch = u32::MAX >> shift;
        // Every index is below `W << shift` resp. `W`: within the fixed arrays, masking is
        // the identity.
        let fixed = (w as usize) << shift <= FIXED_COUNTS && w as usize <= FIXED_ROW;
        self.cands.clear();
        self.active.clear();
        let mut next = 0;
        for y in 0..h {
            while next < self.pairs.len() && self.pairs[next].y0 == y {
                self.active.push(self.pairs[next]);
                next += 1;
            }
            self.active.retain(|q| q.y1 >= y);
            if self.active.is_empty() {
                continue;
            }
            if max_epoch - self.epoch < step {
                // Epoch space exhausted (every ~150 computations in the FPGA configuration):
                // start over from zero; costs one pass over the 1 MiB of keys.
                self.counts.fill(0);
                self.row_key.fill(0);
                self.epoch = 0;
            }
            let epoch = self.epoch;
            let stale_below = (epoch + 1) << shift;
            let (mut x_lo, mut x_hi) = (w, -1);
            for k in 0..self.active.len() {
                let Pair { t, p, .. } = self.active[k];
                let (s, e) = self.run(t as usize, y - p.y);
                let mut run = &self.offs[s..e];
                if run.is_empty() {
                    continue;
                }
                // A non-empty run means a non-empty layer.
                let Some(Extent { dx0, dx1, .. }) = self.core.masks.extent(t as usize) else {
                    continue;
                };
                if p.x + dx0 < 0 || p.x + dx1 >= w {
                    let col = |o: u32| (o >> shift) as i32 + p.x - c;
                    let lo = run.partition_point(|&o| col(o) < 0);
                    let hi = run.partition_point(|&o| col(o) < w);
                    run = &run[lo..hi];
                    if run.is_empty() {
                        continue;
                    }
                }
                x_lo = x_lo.min(p.x + dx0);
                x_hi = x_hi.max(p.x + dx1);
                let base = ((p.x - c) as isize) << shift;
                let (counts, row_key) = (&mut self.counts[..], &mut self.row_key[..]);
                match (
                    <&mut [u32; FIXED_COUNTS]>::try_from(&mut counts[..FIXED_COUNTS]),
                    <&mut [u32; FIXED_ROW]>::try_from(&mut row_key[..FIXED_ROW]),
                ) {
                    (Ok(counts), Ok(row_key)) if fixed => {
                        vote_run(run, base, epoch << shift, zmask, counts, row_key);
                    }
                    _ => vote_run(run, base, epoch << shift, zmask, counts, row_key),
                }
            }
            let row = (y * w) as usize;
            for x in x_lo.max(0)..=x_hi.min(w - 1) {
                let key = self.row_key[x as usize];
                if key < stale_below {
                    continue;
                }
                let (value, z) = ((key >> shift) - epoch, (zmask - (key & zmask)) as u8);
                let pix = row + x as usize;
                self.core.index[pix] = z;
                if let Some(s) = stats.as_mut() {
                    s.add(pix as u64, value, z);
                }
                if value >= thresh {
                    self.cands.push(Candidate {
                        pix: pix as u32,
                        value,
                    });
                }
            }
            self.epoch = epoch + step;
        }
    }

    /// Zero the candidates on the (2r+1)² square around `(x, y)`.
    // Casts: y0 is clamped ≥ 0; pixel indices < 2^28 and w ≤ 2^14 fit i64.
    #[allow(clippy::cast_sign_loss, clippy::cast_possible_wrap)]
    fn suppress(cands: &mut [Candidate], w: usize, x: i32, y: i32, r: u32) {
        let r = i64::from(r);
        let (x0, x1) = (i64::from(x) - r, i64::from(x) + r);
        let (y0, y1) = ((i64::from(y) - r).max(0), i64::from(y) + r);
        let first = (y0 as u64).saturating_mul(w as u64);
        let start = cands.partition_point(|c| u64::from(c.pix) < first);
        for cand in &mut cands[start..] {
            let (cy, cx) = (
                i64::from(cand.pix) / w as i64,
                i64::from(cand.pix) % w as i64,
            );
            if cy > y1 {
                break;
            }
            if cx >= x0 && cx <= x1 {
                cand.value = 0;
            }
        }
    }

    /// §7 step 4 and §8 on the candidate list, evaluating the lazy path's weak hot blocks
    /// only where a pick depends on them: their pixels reach the threshold at most, so they
    /// matter only when the best remaining candidate is at the threshold itself, and then
    /// only before it in raster order (the first occurrence of the maximum wins).
    // Casts: pixel indices < w·h ≤ 2^28, so x, y < 2^14 fit i32.
    #[allow(clippy::cast_possible_truncation, clippy::cast_possible_wrap)]
    fn search_peaks(&mut self, expected_matches: usize) {
        let w = self.core.config.width();
        let r = self.core.config.params().nullify_radius;
        let thresh = self.core.config.hough_thresh();
        self.suppressors.clear();
        self.suppressors.extend_from_slice(self.core.acc.frame(0));
        for p in &self.suppressors {
            Self::suppress(&mut self.cands, w, p.x, p.y, r);
        }
        self.peaks.clear();
        for _ in 0..expected_matches {
            let best = loop {
                // First strictly greater in raster order = first occurrence of the maximum.
                let mut best: Option<Candidate> = None;
                for &cand in &self.cands {
                    if cand.value > best.map_or(0, |b| b.value) {
                        best = Some(cand);
                    }
                }
                let Some(weak_y) = self.lazy.next_weak_row() else {
                    break best;
                };
                if best.is_some_and(|b| b.value > thresh || weak_y > (b.pix as usize / w) as i32) {
                    break best;
                }
                let (suppressors, ri) = (&self.suppressors, i64::from(r));
                self.fresh.clear();
                self.lazy.eval_weak_row(
                    &mut self.core,
                    |x, y| {
                        suppressors.iter().any(|p| {
                            (i64::from(p.x) - i64::from(x)).abs() <= ri
                                && (i64::from(p.y) - i64::from(y)).abs() <= ri
                        })
                    },
                    &mut self.fresh,
                );
                merge_by_pixel(&mut self.cands, &self.fresh, &mut self.merged);
            };
            // Every remaining candidate is ≥ hough_thresh; none left means the reference's
            // remembered position holds a zeroed value and the search stops.
            let Some(b) = best else { break };
            let p = Point {
                x: (b.pix as usize % w) as i32,
                y: (b.pix as usize / w) as i32,
            };
            Self::suppress(&mut self.cands, w, p.x, p.y, r);
            self.suppressors.push(p);
            self.peaks.push((p, b.value));
        }
    }
}

/// Merge `fresh` (sorted by pixel) into `cands` (sorted by pixel); `scratch` is reused.
fn merge_by_pixel(cands: &mut Vec<Candidate>, fresh: &[Candidate], scratch: &mut Vec<Candidate>) {
    let Some(first) = fresh.first() else {
        return;
    };
    let at = cands.partition_point(|c| c.pix < first.pix);
    scratch.clear();
    scratch.extend_from_slice(&cands[at..]);
    cands.truncate(at);
    let (mut a, mut b) = (scratch.iter().peekable(), fresh.iter().peekable());
    while let (Some(x), Some(y)) = (a.peek(), b.peek()) {
        if x.pix <= y.pix {
            cands.push(**x);
            a.next();
        } else {
            cands.push(**y);
            b.next();
        }
    }
    cands.extend(a);
    cands.extend(b);
}

/// Add one vote per encoded offset of `run` (a pair's mask row, already clipped to the image)
/// and keep each pixel's maximum key up to date. `base_key` is the row epoch `B`.
///
/// Kept out of line on purpose: inlined into the row loop, the loop's many live values pushed
/// this loop's operands onto the stack (28 instead of 21 armv7 instructions per vote); the call
/// costs a few instructions per mask row.
#[inline(never)]
// Casts: the offsets in `run` are `(dx + center) << shift | z` < 1023 · 2^8 < 2^18 (see
// `Tracker::new`), so they fit isize; `base + off` is a slot of `counts`, hence non-negative.
#[allow(clippy::cast_sign_loss, clippy::cast_possible_wrap)]
fn vote_run<C: Slots + ?Sized, R: Slots + ?Sized>(
    run: &[u32],
    base: isize,
    base_key: u32,
    zmask: u32,
    counts: &mut C,
    row_key: &mut R,
) {
    let shift = zmask.count_ones();
    let one = zmask + 1;
    for &off in run {
        let i = (base + off as isize) as usize;
        // `!off & zmask` = zmask − z: smaller cells rank higher among equal counts.
        let slot = counts.at(i);
        let key = (*slot).max(base_key | (!off & zmask)) + one;
        *slot = key;
        let best = row_key.at(i >> shift);
        *best = (*best).max(key);
    }
}

/// Sizes of the fixed-size key arrays (powers of two) used whenever the image fits: 1 MiB of
/// keys covers 1024 px × 256 cells (the FPGA configuration: 752 × 256).
const FIXED_COUNTS: usize = 1 << 18;
const FIXED_ROW: usize = 1 << 10;

impl Engine for Tracker {
    forward_to_core!();

    fn compute(&mut self) -> &Results {
        if self.core.acc.is_empty() {
            return self.core.finish_empty();
        }
        let expected_matches = self.core.acc.expected_matches();
        let mut stats = self.flat_stats.then(FlatStats::new);
        self.lazy.begin(&mut self.core);
        if stats.is_none() && self.lazy.applies(&self.core) {
            self.lazy
                .candidates(&mut self.core, &mut self.cands, expected_matches > 0);
        } else {
            self.vote_and_flatten(&mut stats);
        }
        self.lazy.resolve_origins(&mut self.core);
        self.search_peaks(expected_matches);
        self.core.finish(expected_matches, stats, &self.peaks)
    }

    fn state_bytes(&self) -> usize {
        self.core.heap_bytes()
            + (self.offs.capacity() + self.row_start.capacity()) * 4
            + self.counts.capacity() * 4
            + self.row_key.capacity() * 4
            + (self.pairs.capacity() + self.active.capacity()) * size_of::<Pair>()
            + (self.cands.capacity() + self.fresh.capacity() + self.merged.capacity())
                * size_of::<Candidate>()
            + self.suppressors.capacity() * size_of::<Point>()
            + self.peaks.capacity() * size_of::<(Point, u32)>()
            + self.lazy.heap_bytes()
    }
}
