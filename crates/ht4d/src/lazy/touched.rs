// SPDX-License-Identifier: MIT OR Apache-2.0
//! The set of touched pixels (those receiving at least one vote) as a bitmap, built from each
//! mask row's runs of voting columns.

use super::probe::Voter;
use crate::mask::{Extent, Masks};
use crate::slots::Slots;

/// Per layer and mask row, the column runs `[dx0, dx1]` that hold at least one vote.
#[derive(Debug, Clone)]
pub(crate) struct Support {
    center: i32,
    rows: usize,
    /// Per layer: the bounding box of its votes (`Masks::extent`).
    extents: Vec<Option<Extent>>,
    /// CSR over (layer, row `dy + center`): runs `runs[start[k]..start[k + 1]]`.
    start: Vec<u32>,
    runs: Vec<(i16, i16)>,
    /// Words per bitmap row of the image the word offsets below were made for.
    words_per_row: usize,
    /// Per layer: the smallest word column of its rows relative to the point's word (≤ 0).
    first_word: Vec<i32>,
    /// Per (layer, x mod 32): index into `row_ors` of the extent's first row.
    rows_at: Vec<u32>,
    /// Per (layer, x mod 32, row of the extent), and one end: where the row's words begin in
    /// `ors` (the rows of one (layer, phase) follow each other).
    row_ors: Vec<u32>,
    ors: Vec<WordOr>,
}

/// One bitmap word of a mask's support for one x phase: for a point at `x = 32·q + phase`
/// whose extent's first row is image row `y0`, `bits[base + off] |= mask` with
/// `base = y0 · words_per_row + q + first_word` (so `off` ≥ 0). One flat list per (layer,
/// phase) instead of per-row descriptors: most rows are one or two words, and the per-row set-up
/// cost more than their ORs.
#[derive(Debug, Clone, Copy)]
struct WordOr {
    off: u32,
    mask: u32,
}

impl Support {
    // Casts: the mask center and width are ≤ 1023, run and word counts below M × mask width² <
    // 2^27, and mask rows dy + center ≥ 0.
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_possible_wrap
    )]
    pub fn new(masks: &Masks, center: usize, mask_width: usize, image_width: usize) -> Self {
        let c = center as i32;
        let mut start = Vec::with_capacity(masks.len() * mask_width + 1);
        let mut runs = Vec::new();
        let extents: Vec<Option<Extent>> = (0..masks.len()).map(|t| masks.extent(t)).collect();
        for t in 0..masks.len() {
            let mut e = masks.layer(t).iter().peekable();
            for dy in -c..=c {
                start.push(runs.len() as u32);
                let mut open: Option<(i16, i16)> = None;
                while let Some(m) = e.next_if(|m| i32::from(m.dy) == dy) {
                    open = match open {
                        Some((a, b)) if m.dx <= b + 1 => Some((a, b.max(m.dx))),
                        Some(run) => {
                            runs.push(run);
                            Some((m.dx, m.dx))
                        }
                        None => Some((m.dx, m.dx)),
                    };
                }
                runs.extend(open);
            }
        }
        start.push(runs.len() as u32);
        let words_per_row = image_width.div_ceil(32);
        let wpr = words_per_row as i32;
        let (mut first_word, mut rows_at, mut row_ors, mut ors) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (t, extent) in extents.iter().enumerate() {
            let row_runs = |dy: i32| {
                let k = t * mask_width + (dy + c) as usize;
                &runs[start[k] as usize..start[k + 1] as usize]
            };
            let Some(&Extent { dx0, dy0, dy1, .. }) = extent.as_ref() else {
                first_word.push(0);
                rows_at.extend([row_ors.len() as u32; 32]);
                continue;
            };
            // The leftmost word any row reaches at any phase.
            let fmin = (0..32)
                .map(|ph: i32| (ph + dx0).div_euclid(32))
                .min()
                .unwrap_or(0);
            first_word.push(fmin);
            for phase in 0..32 {
                rows_at.push(row_ors.len() as u32);
                for dy in dy0..=dy1 {
                    row_ors.push(ors.len() as u32);
                    let row = row_runs(dy);
                    let (Some(a), Some(b)) = (row.first(), row.last()) else {
                        continue;
                    };
                    let first = (phase + i32::from(a.0)).div_euclid(32);
                    let last = (phase + i32::from(b.1)).div_euclid(32);
                    let at = ors.len();
                    for q in first..=last {
                        ors.push(WordOr {
                            off: ((dy - dy0) * wpr + q - fmin) as u32,
                            mask: 0,
                        });
                    }
                    for &(x0, x1) in row {
                        for x in phase + i32::from(x0)..=phase + i32::from(x1) {
                            ors[at + (x.div_euclid(32) - first) as usize].mask |=
                                1 << x.rem_euclid(32);
                        }
                    }
                }
                row_ors.push(ors.len() as u32);
            }
        }
        Self {
            center: c,
            rows: mask_width,
            extents,
            start,
            runs,
            words_per_row,
            first_word,
            rows_at,
            row_ors,
            ors,
        }
    }

    pub fn heap_bytes(&self) -> usize {
        self.start.capacity() * 4
            + self.runs.capacity() * 4
            + self.extents.capacity() * size_of::<Option<Extent>>()
            + (self.first_word.capacity() + self.rows_at.capacity() + self.row_ors.capacity()) * 4
            + self.ors.capacity() * size_of::<WordOr>()
    }
}

/// A `w`×`h` bitmap, one bit per pixel, rows padded to whole words.
#[derive(Debug, Clone, Default)]
pub(crate) struct Bitmap {
    words_per_row: usize,
    /// The image's words (`used` of them), then zeros up to [`FIXED_BITS`] when they fit.
    bits: Vec<u32>,
    used: usize,
}

/// Bitmap words in a fixed power-of-two array whenever they fit (752 × 480: 11 520 words).
const FIXED_BITS: usize = 1 << 14;

/// OR `ors` into `bits` at `base` (every `base + off` is a word of the image).
// Casts: base + off is a word index of the image (non-negative, see `Bitmap::fill`).
#[allow(clippy::cast_sign_loss, clippy::cast_possible_wrap)]
// Kept out of line: inlined into the engine's large function, the loop reloaded its base
// pointer from the stack on every word (11 instead of 8 armv7 instructions per word).
#[inline(never)]
fn or_words<C: Slots + ?Sized>(bits: &mut C, base: isize, ors: &[WordOr]) {
    for e in ors {
        *bits.at(base.wrapping_add(e.off as isize) as usize) |= e.mask;
    }
}

impl Bitmap {
    /// Mark every pixel that a vote of `voters` lands on (the previous contents are cleared).
    // Casts: image sides ≤ 2^14 fit i32; y0..y1 and x0..x1 are clipped to the image and mask
    // offsets (≥ 0) before conversion.
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_possible_wrap
    )]
    pub fn fill(&mut self, voters: &[Voter], support: &Support, w: usize, h: usize) {
        self.words_per_row = w.div_ceil(32);
        assert_eq!(
            self.words_per_row, support.words_per_row,
            "the support was built for this image width"
        );
        // A power-of-two array when it fits, so the hot loop masks instead of bounds-checking;
        // the words past the image stay 0.
        let used = self.words_per_row * h;
        let len = if used <= FIXED_BITS { FIXED_BITS } else { used };
        if self.bits.len() == len {
            self.bits[..used].fill(0);
        } else {
            self.bits.clear();
            self.bits.resize(len, 0);
        }
        self.used = used;
        let (wi, hi) = (w as i32, h as i32);
        for v in voters {
            let t = v.t as usize;
            let Some(Extent { dx0, dx1, dy0, dy1 }) = support.extents[t] else {
                continue;
            };
            let (y0, y1) = ((v.y + dy0).max(0), (v.y + dy1).min(hi - 1));
            if y0 > y1 {
                continue;
            }
            let mut row = y0 as usize * self.words_per_row;
            if v.x + dx0 >= 0 && v.x + dx1 < wi {
                // Inside the image horizontally: OR the precomputed words of rows y0..=y1.
                let k = support.rows_at[t * 32 + (v.x & 31) as usize] as usize;
                let (r0, r1) = ((y0 - v.y - dy0) as usize, (y1 - v.y - dy0) as usize);
                let (a, b) = (support.row_ors[k + r0], support.row_ors[k + r1 + 1]);
                // The extent's first row may lie above the image; the offsets of rows r0..
                // start at r0 · words_per_row, so every index below is ≥ 0.
                let base = (v.y + dy0) as isize * self.words_per_row as isize
                    + (v.x >> 5) as isize
                    + support.first_word[t] as isize;
                let ors = &support.ors[a as usize..b as usize];
                match <&mut [u32; FIXED_BITS]>::try_from(&mut self.bits[..]) {
                    Ok(fixed) => or_words(fixed, base, ors),
                    Err(_) => or_words(&mut self.bits[..], base, ors),
                }
                continue;
            }
            // Near the left or right border: clip each run of the mask rows.
            let k0 = t * support.rows + (y0 - v.y + support.center) as usize;
            for k in k0..=k0 + (y1 - y0) as usize {
                let (s, e) = (support.start[k] as usize, support.start[k + 1] as usize);
                for &(a, b) in &support.runs[s..e] {
                    let (x0, x1) = (
                        (v.x + i32::from(a)).max(0),
                        (v.x + i32::from(b)).min(wi - 1),
                    );
                    if x0 <= x1 {
                        set_run(&mut self.bits, row, x0 as usize, x1 as usize);
                    }
                }
                row += self.words_per_row;
            }
        }
    }

    /// Call `f(x, y)` for every pixel set in `self` but not in `other` (same size), in raster
    /// order.
    #[cfg(test)]
    pub fn for_each_not_in(&self, other: &Bitmap, f: impl FnMut(i32, i32)) {
        self.for_each_not_in_any(&[other], f);
    }

    /// Call `f(x, y)` for every pixel set in `self` and in none of `others` (same size, or
    /// never filled: empty), in raster order.
    // Casts: bit positions and rows are below an image side ≤ 2^14.
    #[allow(clippy::cast_possible_truncation, clippy::cast_possible_wrap)]
    pub fn for_each_not_in_any(&self, others: &[&Bitmap], mut f: impl FnMut(i32, i32)) {
        if self.words_per_row == 0 {
            return;
        }
        let mut i = 0;
        for (y, row) in self.bits[..self.used]
            .chunks_exact(self.words_per_row)
            .enumerate()
        {
            for (k, &a) in row.iter().enumerate() {
                let mut left = a;
                // Most pixels are touched again by the next computation (the first of
                // `others` in the leavers' ring): stop as soon as none is left.
                for o in others {
                    if left == 0 {
                        break;
                    }
                    left &= !o.bits.get(i + k).copied().unwrap_or(0);
                }
                while left != 0 {
                    f((k * 32 + left.trailing_zeros() as usize) as i32, y as i32);
                    left &= left - 1;
                }
            }
            i += self.words_per_row;
        }
    }

    /// Whether pixel `(x, y)` is set (`false` outside the bitmap or if never filled).
    pub fn contains(&self, x: i32, y: i32) -> bool {
        let (Ok(x), Ok(y)) = (usize::try_from(x), usize::try_from(y)) else {
            return false;
        };
        if x >= self.words_per_row * 32 {
            return false;
        }
        self.bits
            .get(y * self.words_per_row + x / 32)
            .is_some_and(|&word| word >> (x % 32) & 1 != 0)
    }

    pub fn heap_bytes(&self) -> usize {
        self.bits.capacity() * 4
    }
}

/// Set bits `x0..=x1` of the row starting at word `row`.
fn set_run(bits: &mut [u32], row: usize, x0: usize, x1: usize) {
    let (w0, w1) = (row + x0 / 32, row + x1 / 32);
    let head = u32::MAX << (x0 % 32);
    let tail = u32::MAX >> (31 - x1 % 32);
    if w0 == w1 {
        bits[w0] |= head & tail;
        return;
    }
    bits[w0] |= head;
    // At most a few words: an opaque fill value keeps LLVM from calling memset for them
    // (the call costs more than the stores).
    let ones = std::hint::black_box(u32::MAX);
    for word in &mut bits[w0 + 1..w1] {
        *word = ones;
    }
    bits[w1] |= tail;
}
