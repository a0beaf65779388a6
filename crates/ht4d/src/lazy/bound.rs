// SPDX-License-Identifier: MIT OR Apache-2.0
//! Upper bounds of the flattened maximum per pixel block, cheap enough to compute for the
//! whole image, tight enough that few blocks reach `hough_thresh`.
//!
//! A block's bin for cell `z` counts the pairs voting for `z` at any of the block's pixels.
//! Each pair adds at most one to a bin, so a bin count bounds the cell's count at every pixel
//! of the block, and the largest bin count bounds their maxima. Bins are lanes of `u32`
//! counters ([`Lanes`]: nibbles for the FPGA configuration, 2 yaws × 4 pitches per word)
//! holding their count plus a bias, so a lane's top bit says that it reached the threshold.
//! The runs of `(word offset, addend)` per (layer, point phase within a block, block row) are
//! precomputed, so a pair adds its mask row to a block row with one add per touched word, and
//! the OR of the sums tells whether some bin reached the threshold.
//!
//! Two bounds run one after the other: 4×4 blocks over the whole image, then 2×2 blocks only
//! inside the 4×4 blocks that reached the threshold. A 2×2 block's bins count a subset of its
//! 4×4 parent's pairs, so the second pass misses nothing; it is the tighter bound and costs
//! little because few parents are hot. The 2×2 pass also grades its hot blocks: a block that
//! reaches the threshold keeps counting with every lane one lower, so a second top bit means
//! that a bin reached `thresh + 1` (strong); a weak block's pixels reach the threshold at
//! most, which the peak search uses to evaluate them only when it must. (Measured on s06:
//! bins for pairs of neighbouring yaws or pitches in the first pass, 8×8, 8×4 and 4×8
//! first-pass blocks all cost more at the 99th percentile; docs/performance.md.)

use crate::config::Config;
use crate::mask::Masks;
use crate::slots::Slots;

use super::probe::Voter;

/// Whether the bounds can run with `voters` voters and threshold `thresh`: a byte counter
/// holds at most 255 pairs, and the SWAR threshold test needs `1 ≤ thresh < 128` (see `Lanes`).
pub(crate) fn accepts(voters: usize, thresh: u32) -> bool {
    voters <= 255 && (1..128).contains(&thresh)
}

/// Counters of one block row in a fixed power-of-two array whenever they fit (752 px at 2×2,
/// one bin per cell: 376 blocks × 64 words).
const COUNTERS: usize = 1 << 15;

/// One word update of a precomputed run: `counters[block_word(pair) + off] += add`.
#[derive(Debug, Clone, Copy)]
struct Add {
    off: i32,
    add: u32,
}

/// The runs of one (layer, phase): block rows `bdy0 .. bdy0 + rows` relative to the pair's
/// block; row `k`'s adds are `adds[starts[first + k]..starts[first + k + 1]]`.
#[derive(Debug, Clone, Copy, Default)]
struct Phase {
    bdy0: i32,
    rows: i32,
    first: u32,
}

/// The block columns `bdx0 .. bdx0 + count` of one run: column `bdx0 + j`'s adds start at
/// `col_starts[first + j]` within the run (`j = count`: the run's end).
#[derive(Debug, Clone, Copy, Default)]
struct RowCols {
    bdx0: i32,
    count: u32,
    first: u32,
}

/// A voter's runs while it is active: block rows `by0..=by1`.
#[derive(Debug, Clone, Copy)]
struct Pending {
    by0: i32,
    by1: i32,
    /// Index into `starts` of block row `by0`.
    first: u32,
    /// Word offset of the voter's own block in the block row.
    base: i32,
}

/// Hot blocks of one bound pass, as sorted block columns per block row (CSR).
#[derive(Debug, Clone, Default)]
pub(crate) struct HotBlocks {
    /// log2 of (these blocks' side / the side of the pass they restrict).
    ratio: u32,
    start: Vec<u32>,
    xs: Vec<u32>,
    /// With grading (the 2×2 pass), per hot block (in the order of `xs`): whether a bin
    /// reached `hough_thresh + 1` (strong); a weak block's pixels reach at most the
    /// threshold itself. Empty without grading.
    strong: Vec<bool>,
}

impl HotBlocks {
    fn clear(&mut self, rows: usize) {
        self.start.clear();
        self.start.resize(rows + 1, 0);
        self.xs.clear();
        self.strong.clear();
    }

    /// Whether the `j`-th hot block of block row `by` is strong (see `strong`).
    // Casts: `by` is a non-negative block row (< image side ≤ 2^14).
    #[allow(clippy::cast_sign_loss)]
    pub fn strong(&self, by: i32, j: usize) -> bool {
        let k = self.start.get(by as usize).map_or(0, |&s| s as usize) + j;
        self.strong.get(k).copied().unwrap_or(true)
    }

    /// Drop the blocks (of side `1 << shift`) for which `covered(x0, y0, x1, y1)` holds.
    // Casts: block rows and columns are below an image side ≤ 2^14.
    #[allow(clippy::cast_possible_truncation, clippy::cast_possible_wrap)]
    fn retain(&mut self, shift: u32, covered: impl Fn(i32, i32, i32, i32) -> bool) {
        debug_assert!(self.strong.is_empty(), "retain keeps no grades");
        let side = 1i32 << shift;
        let mut kept = 0;
        let mut from = 0;
        for by in 0..self.start.len().saturating_sub(1) {
            let end = self.start[by + 1] as usize;
            let y0 = by as i32 * side;
            for i in from..end {
                let x0 = self.xs[i] as i32 * side;
                if !covered(x0, y0, x0 + side - 1, y0 + side - 1) {
                    self.xs[kept] = self.xs[i];
                    kept += 1;
                }
            }
            from = end;
            self.start[by + 1] = kept as u32;
        }
        self.xs.truncate(kept);
    }

    /// The hot block columns of block row `by`, ascending.
    // Casts: `by` is a non-negative block row (< image side ≤ 2^14).
    #[allow(clippy::cast_sign_loss)]
    pub fn row(&self, by: i32) -> &[u32] {
        match (self.start.get(by as usize), self.start.get(by as usize + 1)) {
            (Some(&s), Some(&e)) => &self.xs[s as usize..e as usize],
            _ => &[],
        }
    }

    fn heap_bytes(&self) -> usize {
        (self.start.capacity() + self.xs.capacity()) * 4 + self.strong.capacity()
    }
}

/// One block bound: the precomputed runs and the counters of one block row.
#[derive(Debug, Clone)]
pub(crate) struct BlockBound {
    /// log2 of the block side.
    shift: u32,
    /// Per layer, per phase `(y mod side) · side + (x mod side)`.
    phases: Vec<Phase>,
    starts: Vec<u32>,
    /// Per entry of `starts`: where each block column's adds begin within the row.
    cols: Vec<RowCols>,
    col_starts: Vec<u16>,
    adds: Vec<Add>,
    /// log2 of the words per block (a power of two, so a word's block is a shift away).
    word_shift: u32,
    lanes: Lanes,
    row: RowCounters,
    pending: Vec<Pending>,
    active: Vec<Pending>,
    /// The parent block row's hot columns as ranges `c..c_end` (scratch of `hot_blocks`).
    ranges: Vec<(i32, i32)>,
}

impl BlockBound {
    /// The bound over blocks of `1 << shift` pixels square.
    // Casts: table lengths are at most M × mask width² ≤ 64 × 1023² < 2^27 entries.
    #[allow(clippy::cast_possible_truncation)]
    pub fn new(config: &Config, masks: &Masks, shift: u32) -> Self {
        let lanes = Lanes::new(config);
        let word_shift = lanes.words().next_power_of_two().trailing_zeros();
        let side = 1i32 << shift;
        let mut phases = Vec::with_capacity(masks.len() << (2 * shift));
        let mut starts = Vec::new();
        let mut cols = Vec::new();
        let mut col_starts = Vec::new();
        let mut adds = Vec::new();
        for t in 0..masks.len() {
            let layer = masks.layer(t);
            for ph in 0..side * side {
                let (ax, ay) = (ph % side, ph / side);
                // (block dy, block dx, word, byte) of every vote, merged over the block.
                let mut words: Vec<(i32, i32, i32, u32)> = layer
                    .iter()
                    .map(|m| {
                        (
                            (ay + i32::from(m.dy)) >> shift,
                            (ax + i32::from(m.dx)) >> shift,
                            lanes.word(m.z),
                            lanes.addend(m.z),
                        )
                    })
                    .collect();
                words.sort_unstable();
                let (bdy0, bdy1) = match (words.first(), words.last()) {
                    (Some(a), Some(b)) => (a.0, b.0),
                    _ => (0, -1),
                };
                phases.push(Phase {
                    bdy0,
                    rows: bdy1 - bdy0 + 1,
                    first: starts.len() as u32,
                });
                let mut i = 0;
                for bdy in bdy0..=bdy1 {
                    starts.push(adds.len() as u32);
                    let row_start = adds.len();
                    while let Some(&(row, bdx, w, _)) = words.get(i).filter(|e| e.0 == bdy) {
                        let mut add = 0;
                        while let Some(e) =
                            words.get(i).filter(|e| (e.0, e.1, e.2) == (row, bdx, w))
                        {
                            add |= e.3;
                            i += 1;
                        }
                        adds.push(Add {
                            off: (bdx << word_shift) + w,
                            add,
                        });
                    }
                    cols.push(column_index(
                        &adds[row_start..],
                        word_shift,
                        &mut col_starts,
                    ));
                }
                starts.push(adds.len() as u32);
                cols.push(RowCols::default());
            }
        }
        Self {
            shift,
            phases,
            starts,
            cols,
            col_starts,
            adds,
            word_shift,
            lanes,
            row: RowCounters {
                word_shift,
                top: lanes.top(),
                ..RowCounters::default()
            },
            pending: Vec::new(),
            active: Vec::new(),
            ranges: Vec::new(),
        }
    }

    /// Find the blocks whose bound reaches `thresh` and store them in `out`. With `within`
    /// (the hot blocks of a bound with `1 << within.ratio` times this block side), only blocks
    /// inside those are counted. Requires [`accepts`]`(voters.len(), thresh)`.
    // Casts: block counts, block rows/columns and list lengths are below the image's pixel count ≤
    // 2^28; the coordinates converted to usize are clamped or checked ≥ 0 first.
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_possible_wrap
    )]
    pub fn hot_blocks(
        &mut self,
        voters: &[Voter],
        (w, h): (usize, usize),
        thresh: u32,
        within: Option<&HotBlocks>,
        out: &mut HotBlocks,
    ) {
        debug_assert!(accepts(voters.len(), thresh));
        let side = 1usize << self.shift;
        let blocks_x = w.div_ceil(side);
        let blocks_y = h.div_ceil(side);
        let words = blocks_x << self.word_shift;
        let counters = &mut self.row;
        debug_assert!(self.lanes.holds(thresh));
        let bias = self.lanes.hit_k(thresh);
        if counters.counters.len() < words || counters.bias != bias {
            // A power of two up to COUNTERS, so the hot loop can mask instead of bounds-check.
            let len = words.max(counters.counters.len());
            counters.counters.clear();
            counters
                .counters
                .resize(if len <= COUNTERS { COUNTERS } else { len }, bias);
            counters.hot.resize(blocks_x, false);
            counters.bias = bias;
        }
        // The 2×2 pass grades its hot blocks (see `HotBlocks::strong`).
        counters.grade = within.is_some();
        counters.ones = self.lanes.ones();
        if counters.strong.len() < blocks_x {
            counters.strong.resize(blocks_x, false);
        }
        out.clear(blocks_y);
        // Words per block of `within`.
        let ratio = within.map_or(0, |hb| hb.ratio);
        let parent_words = 1i32 << (self.word_shift + ratio);
        self.collect(voters);
        self.active.clear();
        let mut next = 0;
        let lim = (blocks_x as i32) << self.word_shift;
        for by in 0..blocks_y as i32 {
            while let Some(&p) = self.pending.get(next).filter(|p| p.by0 <= by) {
                self.active.push(p);
                next += 1;
            }
            // The parent block row's hot columns, as ranges of this pass's words.
            let parents = within.map(|hb| hb.row(by >> hb.ratio));
            if self.active.is_empty() || parents.is_some_and(<[u32]>::is_empty) {
                out.start[by as usize + 1] = out.xs.len() as u32;
                continue;
            }
            if let Some(cols) = parents {
                // Adjacent hot parent columns as ranges `c..c_end`, once per block row.
                self.ranges.clear();
                let mut i = 0;
                while let Some(&c) = cols.get(i) {
                    let mut c_end = c + 1;
                    i += 1;
                    while cols.get(i) == Some(&c_end) {
                        c_end += 1;
                        i += 1;
                    }
                    self.ranges.push((c as i32, c_end as i32));
                }
            }
            // The words from the first hot parent's to the last one's end.
            let span = match (self.ranges.first(), self.ranges.last()) {
                (Some(a), Some(b)) => (a.0 * parent_words, b.1 * parent_words),
                _ => (0, 0),
            };
            let (mut lo, mut hi) = (i32::MAX, i32::MIN);
            // Expired runs leave here, not in a pass of their own (the order of the active
            // runs does not change any count).
            let mut k = 0;
            while let Some(&p) = self.active.get(k) {
                if p.by1 < by {
                    self.active.swap_remove(k);
                    continue;
                }
                k += 1;
                let row = (p.first + (by - p.by0) as u32) as usize;
                let run = &self.adds[self.starts[row] as usize..self.starts[row + 1] as usize];
                let (Some(a), Some(b)) = (run.first(), run.last()) else {
                    continue;
                };
                let (from, to) = (p.base + a.off, p.base + b.off);
                match parents {
                    None => {
                        let (from, to) = (from.max(0), to.min(lim - 1));
                        if from > to {
                            continue;
                        }
                        lo = lo.min(from);
                        hi = hi.max(to);
                        self.row.add_words(run, p.base, from, to);
                    }
                    Some(_) => {
                        // Most runs of a row miss every hot parent: one test for them.
                        if to < span.0 || from >= span.1 {
                            continue;
                        }
                        let rc = self.cols[row];
                        // The run's block columns, in this pass's block units.
                        let own = p.base >> self.word_shift;
                        let (r0, r1) = (own + rc.bdx0, own + rc.bdx0 + rc.count as i32);
                        for &(c, c_end) in &self.ranges {
                            if (c_end << ratio) <= r0 {
                                continue;
                            }
                            if (c << ratio) >= r1 {
                                break;
                            }
                            let j0 = ((c << ratio) - r0).clamp(0, rc.count as i32);
                            let j1 = ((c_end << ratio) - r0).clamp(0, rc.count as i32);
                            if j0 == j1 {
                                continue;
                            }
                            let at = |j: i32| {
                                usize::from(self.col_starts[rc.first as usize + j as usize])
                            };
                            let sub = &run[at(j0)..at(j1)];
                            if c_end * parent_words <= lim {
                                self.row.add_slice(sub, p.base);
                            } else if let Some(e) = sub.last() {
                                // The image's last, partial parent column.
                                let (f, t) = (p.base + sub[0].off, (p.base + e.off).min(lim - 1));
                                self.row.add_words(sub, p.base, f, t);
                            }
                        }
                    }
                }
            }
            match parents {
                None if lo <= hi => {
                    reset(&mut self.row.counters[lo as usize..=hi as usize], bias);
                }
                None => {}
                Some(_) => {
                    for &(c, c_end) in &self.ranges {
                        let start = (c * parent_words) as usize;
                        let end = ((c_end * parent_words).min(lim)) as usize;
                        reset(&mut self.row.counters[start..end], bias);
                    }
                }
            }
            let row = &mut self.row;
            for &b in &row.hot_list {
                row.hot[b as usize] = false;
            }
            row.hot_list.sort_unstable();
            out.xs.extend_from_slice(&row.hot_list);
            out.start[by as usize + 1] = out.xs.len() as u32;
            if row.grade {
                for &b in &row.hot_list {
                    out.strong.push(std::mem::take(&mut row.strong[b as usize]));
                }
            }
            row.hot_list.clear();
        }
    }

    /// Each voter's block rows, in order of the first.
    // Casts: voter frames t < M ≤ 64 and phases < 2^(2·shift) index the phase table; all
    // non-negative.
    #[allow(clippy::cast_sign_loss)]
    fn collect(&mut self, voters: &[Voter]) {
        let side = 1 << self.shift;
        self.pending.clear();
        for v in voters {
            let phase = ((v.y & (side - 1)) << self.shift) + (v.x & (side - 1));
            let ph = self.phases[((v.t as usize) << (2 * self.shift)) + phase as usize];
            if ph.rows > 0 {
                let by0 = (v.y >> self.shift) + ph.bdy0;
                self.pending.push(Pending {
                    by0,
                    by1: by0 + ph.rows - 1,
                    first: ph.first,
                    base: (v.x >> self.shift) << self.word_shift,
                });
            }
        }
        self.pending.sort_unstable_by_key(|p| p.by0);
    }

    pub fn heap_bytes(&self) -> usize {
        self.phases.capacity() * size_of::<Phase>()
            + self.starts.capacity() * 4
            + self.cols.capacity() * size_of::<RowCols>()
            + self.col_starts.capacity() * 2
            + self.adds.capacity() * size_of::<Add>()
            + self.row.heap_bytes()
            + (self.pending.capacity() + self.active.capacity()) * size_of::<Pending>()
            + self.ranges.capacity() * 8
    }
}

/// The counters of the block row being processed and its hot blocks.
#[derive(Debug, Clone, Default)]
struct RowCounters {
    word_shift: u32,
    /// What a counter holds when its block has no vote: [`Lanes::hit_k`] (see [`add_run`]).
    bias: u32,
    /// [`Lanes::top`] of the counters.
    top: u32,
    counters: Vec<u32>,
    hot: Vec<bool>,
    hot_list: Vec<u32>,
    /// Whether hot blocks are graded (the 2×2 pass): a block that first reaches the
    /// threshold stays in the count with every lane one lower, so reaching it again means
    /// `thresh + 1` (strong, then reset).
    grade: bool,
    /// [`Lanes::ones`].
    ones: u32,
    /// Per block of the row: strong (with grading).
    strong: Vec<bool>,
}

impl RowCounters {
    /// Add the words `from..=to` (absolute word indices) of `run` placed at `base`, and record
    /// the blocks where a bin reaches the threshold.
    #[inline(always)]
    fn add_words(&mut self, run: &[Add], base: i32, from: i32, to: i32) {
        let (l, r) = if base + run[0].off == from && base + run[run.len() - 1].off == to {
            (0, run.len())
        } else {
            (
                run.partition_point(|e| base + e.off < from),
                run.partition_point(|e| base + e.off <= to),
            )
        };
        self.add_slice(&run[l..r], base);
    }

    /// Add every word of `run` placed at `base` (all within the block row), and record the
    /// blocks where a bin reaches the threshold. Inlined with [`RowCounters::add_words`]: they
    /// run once per (voter, block row), thousands of times per computation.
    #[inline(always)]
    // Casts: base + offset lands inside the block row's counters (non-negative, < image pixels ≤
    // 2^28); block numbers are < 2^28.
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    fn add_slice(&mut self, run: &[Add], base: i32) {
        let hit = match <&mut [u32; COUNTERS]>::try_from(&mut self.counters[..]) {
            Ok(fixed) => add_run(run, base, fixed),
            Err(_) => add_run(run, base, &mut self.counters[..]),
        };
        if hit & self.top == 0 {
            return;
        }
        // Rare: find the words of this run that reach the threshold.
        for e in run {
            let i = (base + e.off) as usize;
            if self.counters[i] & self.top == 0 {
                continue;
            }
            let blk = i >> self.word_shift;
            let first = blk << self.word_shift;
            let block = first..first + (1 << self.word_shift);
            if !self.hot[blk] {
                self.hot[blk] = true;
                self.hot_list.push(blk as u32);
                if self.grade {
                    // Weak for now: one lower in every lane (each is ≥ 1, the bias), so a
                    // top bit from here on means `thresh + 1`. The words of this run in the
                    // block after this one reach at most `thresh` in this run: no top bit
                    // after the decrement either.
                    for word in &mut self.counters[block] {
                        *word -= self.ones;
                    }
                    continue;
                }
            } else if self.grade {
                self.strong[blk] = true;
            }
            // The block's counters are no longer needed: resetting them keeps later runs
            // through it off this path.
            reset(&mut self.counters[block], self.bias);
        }
    }

    fn heap_bytes(&self) -> usize {
        self.counters.capacity() * 4
            + self.hot.capacity()
            + self.hot_list.capacity() * 4
            + self.strong.capacity()
    }
}

/// The column index of one run (adds sorted by offset), appended to `col_starts`.
// Casts: column offsets are within the mask (width ≤ 1023) and the index length is below M × mask
// width² < 2^27.
#[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
fn column_index(run: &[Add], word_shift: u32, col_starts: &mut Vec<u16>) -> RowCols {
    let (Some(a), Some(b)) = (run.first(), run.last()) else {
        return RowCols::default();
    };
    let (bdx0, bdx1) = (a.off >> word_shift, b.off >> word_shift);
    let first = col_starts.len() as u32;
    for bdx in bdx0..=bdx1 + 1 {
        let k = run.partition_point(|e| e.off >> word_shift < bdx);
        col_starts.push(u16::try_from(k).expect("a mask row has fewer than 65536 adds"));
    }
    RowCols {
        bdx0,
        count: (bdx1 - bdx0 + 1) as u32,
        first,
    }
}

/// Add one pair's run to the block row's counters; returns the OR of the words it wrote, whose
/// [`Lanes::top`] bits say whether a bin has reached the threshold. The counters hold their
/// count plus [`Lanes::hit_k`] in every lane (`2^(bits − 1) − thresh`), so a lane's top bit is
/// set exactly when its count reaches the threshold, and as no lane's count exceeds it (see
/// [`Lanes`]), no lane carries into the next. Kept out of line so the loop gets the registers
/// to itself: one test per run, not per word.
#[inline(never)]
// Casts: base + offset lands inside the counters (non-negative, < image pixels ≤ 2^28).
#[allow(clippy::cast_sign_loss)]
fn add_run<C: Slots + ?Sized>(run: &[Add], base: i32, counters: &mut C) -> u32 {
    let mut any = 0;
    // Two words per iteration: less loop overhead (measured: four were no better).
    let pairs = run.chunks_exact(2);
    let rest = pairs.remainder();
    for two in pairs {
        let (a, b) = (two[0], two[1]);
        let slot = counters.at((base + a.off) as usize);
        *slot = slot.wrapping_add(a.add);
        any |= *slot;
        let slot = counters.at((base + b.off) as usize);
        *slot = slot.wrapping_add(b.add);
        any |= *slot;
    }
    for e in rest {
        let slot = counters.at((base + e.off) as usize);
        *slot = slot.wrapping_add(e.add);
        any |= *slot;
    }
    // Masked once per run (by the caller), not per word.
    any
}

/// Set every lane of `words` to its empty value `bias` (a word whose four bytes are equal:
/// one `memset`).
fn reset(words: &mut [u32], bias: u32) {
    let [b, ..] = bias.to_le_bytes();
    debug_assert_eq!(bias, u32::from_le_bytes([b; 4]));
    bytemuck::cast_slice_mut::<u32, u8>(words).fill(b);
}

/// How the bins are packed into `u32` counters: `bits` per bin (8 or 4), each bin a lane.
///
/// No lane's biased count ever exceeds `2^(bits − 1)` (a run adds at most one to each lane,
/// and a block with a lane reaching the threshold is lowered by one or reset before the next
/// run), so a lane needs only `thresh < 2^(bits − 1)` (a bias of at least 1, for the lowering):
/// nibbles when `thresh ≤ 7` (the FPGA configuration: 7), bytes up to 127 ([`accepts`]).
/// Nibbles halve the counters to clear and put twice the cells in a word, so a pair's run
/// touches fewer words.
///
/// A word holds two neighbouring yaws × `lanes / 2` neighbouring pitches: a pair's votes in a
/// block are a few neighbouring cells of both kinds, and on the FPGA masks this shape touches
/// 12 % fewer words per 4×4 block than runs of pitches of one yaw (8 pitches: 6 410 word
/// updates for one point of every age, 2 yaws × 4 pitches: 5 636).
#[derive(Debug, Clone, Copy)]
struct Lanes {
    bits: u8,
    /// `pitch_steps` P (cell `z = P · yaw + pitch`).
    pitches: u16,
    /// Pitch groups per yaw pair: `⌈P / (lanes / 2)⌉`.
    groups: u16,
    yaw_pairs: u16,
}

impl Lanes {
    fn new(config: &Config) -> Self {
        let bits = if config.hough_thresh() < 8 { 4 } else { 8 };
        let per_pair = usize::from(32 / bits / 2);
        let p = config.params();
        let small = |n: usize| u16::try_from(n).expect("P · Y ≤ 256 (validated)");
        Self {
            bits,
            pitches: small(p.pitch_steps),
            groups: small(p.pitch_steps.div_ceil(per_pair)),
            yaw_pairs: small(p.yaw_steps.div_ceil(2)),
        }
    }

    /// Pitches per word and yaw.
    fn per_pair(self) -> u16 {
        u16::from(32 / self.bits / 2)
    }

    /// Words per block (some lanes stay unused when P or Y does not divide evenly).
    fn words(self) -> usize {
        usize::from(self.groups) * usize::from(self.yaw_pairs)
    }

    /// The word of cell `z` in its block.
    fn word(self, z: u8) -> i32 {
        let (yaw, pitch) = (u16::from(z) / self.pitches, u16::from(z) % self.pitches);
        i32::from(yaw / 2) * i32::from(self.groups) + i32::from(pitch / self.per_pair())
    }

    /// The word addend of one vote for cell `z` (in [`Lanes::word`]).
    fn addend(self, z: u8) -> u32 {
        let (yaw, pitch) = (u16::from(z) / self.pitches, u16::from(z) % self.pitches);
        let lane = (yaw % 2) * self.per_pair() + pitch % self.per_pair();
        1 << (u32::from(self.bits) * u32::from(lane))
    }

    /// Whether a lane holds counts up to `thresh` with the bias of [`Lanes::hit_k`], and the
    /// bias is at least 1 (so the 2×2 pass's grading can lower every lane by one).
    fn holds(self, thresh: u32) -> bool {
        (1..1 << (self.bits - 1)).contains(&thresh)
    }

    /// One in every lane: `0x01010101` or `0x11111111`.
    fn ones(self) -> u32 {
        u32::MAX / ((1 << self.bits) - 1)
    }

    /// The top bit of every lane.
    fn top(self) -> u32 {
        self.ones() << (self.bits - 1)
    }

    /// The bias for `thresh`, `2^(bits − 1) − thresh` in every lane: a biased lane's top bit
    /// is set exactly when its count reaches `thresh`, and one that holds `thresh` does not
    /// carry into the next lane.
    fn hit_k(self, thresh: u32) -> u32 {
        ((1 << (self.bits - 1)) - thresh) * self.ones()
    }
}

/// Both passes: 4×4 blocks, then 2×2 blocks inside the hot 4×4 ones.
#[derive(Debug, Clone)]
pub(crate) struct TwoPass {
    coarse: BlockBound,
    fine: BlockBound,
    coarse_hot: HotBlocks,
    /// The hot 2×2 blocks of the last [`TwoPass::run`].
    pub hot: HotBlocks,
}

/// log2 of the first pass's block side.
const COARSE_SHIFT: u32 = 2;

/// Side of the fine pass's blocks in pixels.
pub(crate) const FINE_SIDE: i32 = 2;

impl TwoPass {
    pub fn new(config: &Config, masks: &Masks) -> Self {
        Self {
            coarse: BlockBound::new(config, masks, COARSE_SHIFT),
            fine: BlockBound::new(config, masks, 1),
            coarse_hot: HotBlocks {
                ratio: COARSE_SHIFT - 1,
                ..HotBlocks::default()
            },
            hot: HotBlocks::default(),
        }
    }

    /// Compute the hot 2×2 blocks into [`TwoPass::hot`], leaving out the 4×4 blocks for
    /// which `covered(x0, y0, x1, y1)` (their pixel box) says no pixel can be a peak.
    pub fn run(
        &mut self,
        voters: &[Voter],
        size: (usize, usize),
        thresh: u32,
        covered: impl Fn(i32, i32, i32, i32) -> bool,
    ) {
        self.coarse
            .hot_blocks(voters, size, thresh, None, &mut self.coarse_hot);
        self.coarse_hot.retain(COARSE_SHIFT, covered);
        self.fine
            .hot_blocks(voters, size, thresh, Some(&self.coarse_hot), &mut self.hot);
    }

    pub fn heap_bytes(&self) -> usize {
        self.coarse.heap_bytes()
            + self.fine.heap_bytes()
            + self.coarse_hot.heap_bytes()
            + self.hot.heap_bytes()
    }
}
