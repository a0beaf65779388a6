// SPDX-License-Identifier: MIT OR Apache-2.0
//! The lazy evaluation of one result computation: exact flattened values only where the
//! results can depend on them.
//!
//! After flattening, the reference reads its per-pixel matrices in three places only:
//! - the maxima of the peak search (§8), where only pixels reaching `hough_thresh` can matter;
//! - the cell index at each origin (§9): the newest frame's points and the peaks;
//! - implicitly, the index it leaves behind for later computations (stale reads, §2).
//!
//! So this module computes exact values (with [`probe::Probe`]) only at:
//! - the pixels of the 2×2 blocks whose upper bound ([`bound::TwoPass`]) reaches
//!   `hough_thresh` — the peak candidates — and of those, only the pixels outside the
//!   newest points' suppression squares (the search blanks them before it picks), none when
//!   the search takes no peak, and in the weak blocks (bound exactly the threshold) only
//!   when the search needs them ([`Lazy::eval_weak_row`]);
//! - the newest frame's points;
//! - the pixels that stop being touched ("leavers"): their index is frozen until they are
//!   touched again, at the value of the last computation that touched them. It is read only
//!   at an origin that no vote lands on (the newest frame never votes, so one of its points
//!   can sit on an untouched pixel). So the last [`DEFER`] computations' touched bitmaps and
//!   binned voters are kept: a pixel is fixed only once it has not been touched for
//!   `DEFER + 1` computations (most leavers are touched again before that and never need
//!   it), and an origin on an untouched pixel that left more recently is evaluated with the
//!   voters of the newest kept computation that touched it. So the stored index, or that
//!   evaluation, is the reference's at every pixel that is not touched.

mod bound;
mod cells;
mod probe;
mod touched;

use std::collections::VecDeque;

use crate::engine::Core;
use crate::Point;

use bound::{TwoPass, FINE_SIDE};
use cells::CellTable;
use probe::{Probe, Voter};
use touched::{Bitmap, Support};

/// A pixel whose exact flattened maximum reaches `hough_thresh`, in raster order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Candidate {
    pub pix: u32,
    pub value: u32,
}

/// How many past computations keep their touched bitmap and binned voters, so that their
/// leavers are fixed only if they stay untouched (measured on s06: see docs/performance.md).
const DEFER: usize = 6;

/// The touched pixels and binned voters of one computation.
#[derive(Debug, Clone, Default)]
struct Slot {
    touched: Bitmap,
    probe: Probe,
}

impl Slot {
    fn heap_bytes(&self) -> usize {
        self.touched.heap_bytes() + self.probe.heap_bytes()
    }
}

/// State of the lazy path; `cur` is the last computation that voted.
#[derive(Debug, Clone)]
pub(crate) struct Lazy {
    cells: CellTable,
    support: Support,
    bound: TwoPass,
    voters: Vec<Voter>,
    cur: Slot,
    /// The computations before `cur` whose leavers are not fixed yet, oldest first
    /// (at most [`DEFER`]).
    past: VecDeque<Slot>,
    spare: Slot,
    /// Scratch of [`Lazy::candidates`]: one row's suppressed columns.
    blanked: Vec<(i64, i64)>,
    /// The weak hot 2×2 blocks of this computation, `(block row, block column)` in raster
    /// order, and how many [`Lazy::eval_weak_row`] has evaluated.
    weak: Vec<(i32, u32)>,
    weak_next: usize,
}

impl Lazy {
    pub fn new(core: &Core) -> Self {
        Self {
            cells: CellTable::new(&core.masks),
            support: Support::new(
                &core.masks,
                core.tables.center,
                core.tables.mask_width,
                core.config.width(),
            ),
            bound: TwoPass::new(&core.config, &core.masks),
            voters: Vec::new(),
            cur: Slot::default(),
            past: VecDeque::with_capacity(DEFER + 1),
            spare: Slot::default(),
            blanked: Vec::new(),
            weak: Vec::new(),
            weak_next: 0,
        }
    }

    /// Start a computation: collect this computation's voters and touched pixels, then fix
    /// the index of the pixels that the oldest kept computation touched and no later one
    /// does. Every engine path calls this before it writes the index, and
    /// [`Lazy::resolve_origins`] after.
    // Casts: voter frames t < M ≤ 64; points are validated image points (non-negative).
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    pub fn begin(&mut self, core: &mut Core) {
        let prev = std::mem::replace(&mut self.cur, std::mem::take(&mut self.spare));
        self.weak.clear();
        self.weak_next = 0;
        self.past.push_back(prev);
        self.voters.clear();
        for (t, frame) in core.acc.frames().enumerate() {
            if core.masks.extent(t).is_some() {
                self.voters.extend(frame.iter().map(|p| Voter {
                    x: p.x,
                    y: p.y,
                    t: t as u32,
                }));
            }
        }
        let (w, h) = (core.config.width(), core.config.height());
        self.cur.touched.fill(&self.voters, &self.support, w, h);
        self.cur.probe.build(&self.voters, &self.cells, w, h);
        if self.past.len() > DEFER {
            if let Some(mut old) = self.past.pop_front() {
                let mut later = [&self.cur.touched; DEFER + 1];
                for (slot, s) in later.iter_mut().zip(&self.past) {
                    *slot = &s.touched;
                }
                let (cells, index) = (&self.cells, &mut core.index);
                old.touched.for_each_not_in_any(&later, |x, y| {
                    if let Some((_, z)) = old.probe.eval(cells, x, y) {
                        index[y as usize * w + x as usize] = z;
                    }
                });
                self.spare = old;
            }
        }
    }

    /// Give the newest frame's points that no vote of this computation lands on the index
    /// of the newest kept computation that touched them (see the module docs). Call after
    /// the engine path has written the index of the touched pixels.
    // Casts: origins are validated image points (0 ≤ x < w, 0 ≤ y < h).
    #[allow(clippy::cast_sign_loss)]
    pub fn resolve_origins(&mut self, core: &mut Core) {
        let w = core.config.width();
        for &Point { x, y } in core.acc.frame(0) {
            if self.cur.touched.contains(x, y) {
                continue;
            }
            for slot in self.past.iter_mut().rev() {
                if slot.touched.contains(x, y) {
                    if let Some((_, z)) = slot.probe.eval(&self.cells, x, y) {
                        core.index[y as usize * w + x as usize] = z;
                    }
                    break;
                }
            }
        }
    }

    /// Whether [`Lazy::candidates`] can run for this computation (otherwise the caller uses
    /// the full row engine): see [`bound::accepts`].
    pub fn applies(&self, core: &Core) -> bool {
        bound::accepts(self.voters.len(), core.config.hough_thresh())
    }

    /// The peak candidates of the strong hot blocks in raster order, and the index at the
    /// newest frame's points. The weak hot blocks (whose pixels reach the threshold at most,
    /// see `HotBlocks::strong`) are kept for [`Lazy::eval_weak_row`]: the peak search needs
    /// them only when it picks a pixel of the threshold itself, and then only before that
    /// pixel in raster order.
    ///
    /// Only what the peak search (§8) can pick is a candidate: pixels inside the suppression
    /// square (half side `nullify_radius`) of a newest point are blanked before the search
    /// starts, so they are neither evaluated nor listed; and with `peaks_wanted == false`
    /// (`expected_matches` is 0: the search takes no peak) there are none. The index of
    /// a pixel that is evaluated but not a candidate is never read: later reads at an
    /// untouched pixel go through the ring (module docs), so skipping it changes nothing.
    // Casts: block rows and pixel coordinates are below an image side ≤ 2^14 and pixel indices
    // below 2^28; x, y are checked ≥ 0 and inside the image before they index.
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_possible_wrap
    )]
    pub fn candidates(&mut self, core: &mut Core, cands: &mut Vec<Candidate>, peaks_wanted: bool) {
        let (w, h) = (core.config.width(), core.config.height());
        let thresh = core.config.hough_thresh();
        cands.clear();
        if peaks_wanted {
            let r = i64::from(core.config.params().nullify_radius);
            let newest = core.acc.frame(0);
            // A block inside one suppression square holds no candidate.
            self.bound
                .run(&self.voters, (w, h), thresh, |x0, y0, x1, y1| {
                    newest.iter().any(|p| {
                        let (px, py) = (i64::from(p.x), i64::from(p.y));
                        px - r <= i64::from(x0)
                            && i64::from(x1) <= px + r
                            && py - r <= i64::from(y0)
                            && i64::from(y1) <= py + r
                    })
                });
            let rows = h.div_ceil(FINE_SIDE as usize) as i32;
            for by in 0..rows {
                let blocks = self.bound.hot.row(by);
                if blocks.is_empty() {
                    continue;
                }
                for dy in 0..FINE_SIDE {
                    let y = by * FINE_SIDE + dy;
                    if y as usize >= h {
                        continue;
                    }
                    // The blanked columns of this row, as closed intervals.
                    self.blanked.clear();
                    self.blanked.extend(
                        core.acc
                            .frame(0)
                            .iter()
                            .filter(|p| (i64::from(p.y) - i64::from(y)).abs() <= r)
                            .map(|p| (i64::from(p.x) - r, i64::from(p.x) + r)),
                    );
                    for (j, &bx) in blocks.iter().enumerate() {
                        if !self.bound.hot.strong(by, j) {
                            // Evaluated only if the peak search needs it (`eval_weak_row`).
                            if dy == 0 {
                                self.weak.push((by, bx));
                            }
                            continue;
                        }
                        for dx in 0..FINE_SIDE {
                            let x = bx as i32 * FINE_SIDE + dx;
                            if x as usize >= w
                                || self
                                    .blanked
                                    .iter()
                                    .any(|&(a, b)| (a..=b).contains(&i64::from(x)))
                            {
                                continue;
                            }
                            push_if_candidate(
                                &mut self.cur.probe,
                                &self.cells,
                                core,
                                (x, y),
                                cands,
                            );
                        }
                    }
                }
            }
        }
        for &Point { x, y } in core.acc.frame(0) {
            if let Some((_, z)) = self.cur.probe.eval(&self.cells, x, y) {
                core.index[y as usize * w + x as usize] = z;
            }
        }
    }

    /// The first pixel row of the weak hot blocks not evaluated yet, `None` if there are none.
    pub fn next_weak_row(&self) -> Option<i32> {
        self.weak.get(self.weak_next).map(|&(by, _)| by * FINE_SIDE)
    }

    /// Evaluate the weak hot blocks of the next block row that has any: push their pixels
    /// that reach the threshold (no more than it: see `HotBlocks::strong`) to `out` in raster
    /// order, except those for which `suppressed(x, y)` holds, and store their index.
    // Casts: pixel coordinates are below an image side ≤ 2^14 and checked inside the image.
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_possible_wrap
    )]
    pub fn eval_weak_row(
        &mut self,
        core: &mut Core,
        suppressed: impl Fn(i32, i32) -> bool,
        out: &mut Vec<Candidate>,
    ) {
        let Some(&(by, _)) = self.weak.get(self.weak_next) else {
            return;
        };
        let (w, h) = (core.config.width(), core.config.height());
        let rest = &self.weak[self.weak_next..];
        let row = &rest[..rest
            .iter()
            .position(|&(b, _)| b != by)
            .unwrap_or(rest.len())];
        for dy in 0..FINE_SIDE {
            let y = by * FINE_SIDE + dy;
            for &(_, bx) in row {
                for dx in 0..FINE_SIDE {
                    let x = bx as i32 * FINE_SIDE + dx;
                    if x as usize >= w || y as usize >= h || suppressed(x, y) {
                        continue;
                    }
                    push_if_candidate(&mut self.cur.probe, &self.cells, core, (x, y), out);
                }
            }
        }
        self.weak_next += row.len();
    }

    pub fn heap_bytes(&self) -> usize {
        self.cells.heap_bytes()
            + self.support.heap_bytes()
            + self.bound.heap_bytes()
            + self.voters.capacity() * size_of::<Voter>()
            + self.cur.heap_bytes()
            + self.spare.heap_bytes()
            + self.blanked.capacity() * size_of::<(i64, i64)>()
            + self.weak.capacity() * size_of::<(i32, u32)>()
            + self.past.capacity() * size_of::<Slot>()
            + self.past.iter().map(Slot::heap_bytes).sum::<usize>()
    }
}

/// Evaluate pixel `(x, y)` (inside the image) exactly; if it reaches `hough_thresh`, store its
/// cell in the index and append it to `out` (callers visit pixels in raster order).
// Casts: x, y are image points (non-negative, < 2^14); pixel indices are below 2^28.
#[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
fn push_if_candidate(
    probe: &mut Probe,
    cells: &CellTable,
    core: &mut Core,
    (x, y): (i32, i32),
    out: &mut Vec<Candidate>,
) {
    let Some((value, z)) = probe.eval(cells, x, y) else {
        return;
    };
    if value >= core.config.hough_thresh() {
        let pix = y as usize * core.config.width() + x as usize;
        core.index[pix] = z;
        out.push(Candidate {
            pix: pix as u32,
            value,
        });
    }
}

#[cfg(test)]
mod tests {
    //! Each part against a brute-force transcription of §5–§6 on the same voters: every vote
    //! of every voter counted into a dense per-pixel, per-cell table.
    use super::*;
    use crate::config::{Config, Params};
    use crate::engine::Core;

    /// Dense counts `[pixel][z]` of `voters`, clipped to the image.
    fn dense(core: &Core, voters: &[Voter]) -> Vec<[u32; 256]> {
        let (w, h) = (core.config.width() as i32, core.config.height() as i32);
        let mut counts = vec![[0u32; 256]; (w * h) as usize];
        for v in voters {
            for m in core.masks.layer(v.t as usize) {
                let (x, y) = (v.x + i32::from(m.dx), v.y + i32::from(m.dy));
                if x >= 0 && y >= 0 && x < w && y < h {
                    counts[(y * w + x) as usize][usize::from(m.z)] += 1;
                }
            }
        }
        counts
    }

    /// The reference's flattening of one pixel: (max, first z reaching it), `None` untouched.
    fn flatten(cells: &[u32; 256]) -> Option<(u32, u8)> {
        let (mut best, mut z) = (0, 0);
        for (k, &c) in cells.iter().enumerate() {
            if c > best {
                (best, z) = (c, k as u8);
            }
        }
        (best > 0).then_some((best, z))
    }

    /// Deterministic pseudo-random voters: clusters (so counts reach the threshold), strays
    /// and points on the image border.
    fn voters(core: &Core, seed: u64, n: usize) -> Vec<Voter> {
        let mut s = seed;
        let mut next = move |m: u64| {
            s = s
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((s >> 33) % m) as i32
        };
        let (w, h) = (core.config.width() as u64, core.config.height() as u64);
        let ages = core.masks.len() as u64;
        let (cx, cy) = (next(w), next(h));
        (0..n)
            .map(|k| {
                let t = 1 + next(ages - 1) as u32;
                let (x, y) = match k % 4 {
                    0 | 1 => (
                        (cx + next(9) - 4).clamp(0, w as i32 - 1),
                        (cy + next(9) - 4).clamp(0, h as i32 - 1),
                    ),
                    2 => (next(w), next(h)),
                    _ => (if next(2) == 0 { 0 } else { w as i32 - 1 }, next(h)),
                };
                Voter { x, y, t }
            })
            .collect()
    }

    fn core(width: u32, height: u32, m: usize) -> Core {
        let params = Params {
            accumulator_length: m,
            image_width: width,
            image_height: height,
            ..Params::default()
        };
        Core::new(Config::new(params, vec![vec![true; m]]).unwrap())
    }

    #[test]
    fn probe_bitmap_and_bounds_agree_with_brute_force() {
        // FPGA masks on a small, odd-sized image (partial blocks, bins and words): threshold
        // 7, nibble counters.
        probe_bitmap_and_bounds_agree(14);
    }

    #[test]
    fn bounds_with_byte_counters_agree_with_brute_force() {
        // Threshold 10: above a nibble's range, so the bounds count in bytes.
        probe_bitmap_and_bounds_agree(20);
    }

    fn probe_bitmap_and_bounds_agree(m: usize) {
        let core = core(101, 77, m);
        let lazy = Lazy::new(&core);
        let (w, h) = (core.config.width(), core.config.height());
        let thresh = core.config.hough_thresh();
        let mut probe = Probe::default();
        let (mut bitmap, mut bound) = (Bitmap::default(), TwoPass::new(&core.config, &core.masks));
        let (mut reached, mut above) = (0, 0);
        for seed in 0..12 {
            let vs = voters(&core, seed, 40 + seed as usize * 15);
            let counts = dense(&core, &vs);
            probe.build(&vs, &lazy.cells, w, h);
            bitmap.fill(&vs, &lazy.support, w, h);
            bound.run(&vs, (w, h), thresh, |_, _, _, _| false);
            let mut touched = Vec::new();
            bitmap.for_each_not_in(&Bitmap::default(), |x, y| touched.push((x, y)));
            let mut expect_touched = Vec::new();
            for y in 0..h as i32 {
                for x in 0..w as i32 {
                    let exact = flatten(&counts[y as usize * w + x as usize]);
                    assert_eq!(
                        probe.eval(&lazy.cells, x, y),
                        exact,
                        "seed {seed} ({x}, {y})"
                    );
                    if exact.is_some() {
                        expect_touched.push((x, y));
                    }
                    if let Some((v, _)) = exact.filter(|&(v, _)| v >= thresh) {
                        reached += 1;
                        let hot = bound.hot.row(y / FINE_SIDE);
                        let j = hot.iter().position(|&bx| bx == (x / FINE_SIDE) as u32);
                        assert!(
                            j.is_some(),
                            "seed {seed}: ({x}, {y}) reaches {thresh} outside the hot blocks"
                        );
                        // A weak block's pixels reach the threshold at most.
                        if v > thresh {
                            above += 1;
                            assert!(
                                j.is_some_and(|j| bound.hot.strong(y / FINE_SIDE, j)),
                                "seed {seed}: ({x}, {y}) reaches {v} in a weak block"
                            );
                        }
                    }
                }
            }
            assert_eq!(touched, expect_touched, "seed {seed}: touched pixels");
        }
        assert!(
            reached > 50 && above > 10,
            "the scenes must reach the threshold, and exceed it, often ({reached}, {above})"
        );
    }

    #[test]
    fn leavers_are_the_pixels_touched_before_and_not_now() {
        let core = core(90, 60, 14);
        let lazy = Lazy::new(&core);
        let (w, h) = (core.config.width(), core.config.height());
        let (a, b) = (voters(&core, 1, 30), voters(&core, 2, 30));
        let (mut before, mut now) = (Bitmap::default(), Bitmap::default());
        before.fill(&a, &lazy.support, w, h);
        now.fill(&b, &lazy.support, w, h);
        let (ca, cb) = (dense(&core, &a), dense(&core, &b));
        let mut leavers = Vec::new();
        before.for_each_not_in(&now, |x, y| leavers.push((x, y)));
        let expect: Vec<_> = (0..h as i32)
            .flat_map(|y| (0..w as i32).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let k = y as usize * w + x as usize;
                flatten(&ca[k]).is_some() && flatten(&cb[k]).is_none()
            })
            .collect();
        assert!(!expect.is_empty());
        assert_eq!(leavers, expect);
        // Against several bitmaps: only what none of them holds; membership per pixel.
        let c = voters(&core, 3, 30);
        let mut third = Bitmap::default();
        third.fill(&c, &lazy.support, w, h);
        let cc = dense(&core, &c);
        let mut left = Vec::new();
        before.for_each_not_in_any(&[&now, &third], |x, y| left.push((x, y)));
        let expect: Vec<_> = expect
            .into_iter()
            .filter(|&(x, y)| flatten(&cc[y as usize * w + x as usize]).is_none())
            .collect();
        assert_eq!(left, expect);
        for y in -1..=h as i32 {
            for x in -1..=w as i32 {
                let inside = x >= 0 && y >= 0 && x < w as i32 && y < h as i32;
                let set = inside && flatten(&ca[y as usize * w + x as usize]).is_some();
                assert_eq!(before.contains(x, y), set, "({x}, {y})");
            }
        }
    }
}
