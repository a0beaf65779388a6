// SPDX-License-Identifier: MIT OR Apache-2.0
//! Exact evaluation of single pixels: the flattened maximum and its cell, computed from the
//! voting pairs whose mask box contains the pixel, without any image-sized state.
//!
//! The pairs are binned on a coarse grid by their mask's bounding box, so a pixel only looks
//! at the pairs of its bin. The 256 counters (indexed by rank `255 − z`) are keys
//! `(count << 8) | (255 − z)` as in the row engine: the largest key is the reference's
//! flattening result (largest count, ties to the smallest `z`), and each evaluation starts a
//! fresh epoch instead of clearing them.

use super::cells::{CellTable, Window};

/// log2 of the bin side in pixels.
const BIN_SHIFT: u32 = 4;

/// A (frame, point) pair that votes: a point of age `t` at `(x, y)`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct Voter {
    pub x: i32,
    pub y: i32,
    pub t: u32,
}

/// The voters of one computation, binned for per-pixel evaluation.
#[derive(Debug, Clone, Default)]
pub(crate) struct Probe {
    bins_x: usize,
    /// CSR: the mask boxes of the voters of bin `b` are `items[start[b]..start[b + 1]]`.
    start: Vec<u32>,
    items: Vec<Window>,
    keys: Vec<u32>,
    epoch: u32,
    /// Epoch advance per evaluation: one more than the largest possible count.
    step: u32,
}

impl Probe {
    /// Bin `voters` for a `w`×`h` image (no allocation once the buffers have grown).
    pub fn build(&mut self, voters: &[Voter], cells: &CellTable, w: usize, h: usize) {
        let bins_x = w.div_ceil(1 << BIN_SHIFT);
        let bins_y = h.div_ceil(1 << BIN_SHIFT);
        self.bins_x = bins_x;
        self.start.clear();
        self.start.resize(bins_x * bins_y + 1, 0);
        if self.keys.is_empty() {
            self.keys = vec![0; 256];
            self.epoch = 1;
        }
        self.step = u32::try_from(voters.len())
            .unwrap_or(u32::MAX)
            .saturating_add(1);
        // Two passes: count per bin, then place (a voter's bins are a rectangle: one slice
        // per bin row).
        for v in voters {
            let Some((_, (bx0, bx1, by0, by1))) = placed(cells, v, w, h) else {
                continue;
            };
            for by in by0..=by1 {
                for n in &mut self.start[by * bins_x + bx0..=by * bins_x + bx1] {
                    *n += 1;
                }
            }
        }
        let mut sum = 0;
        for s in &mut self.start {
            let n = *s;
            *s = sum;
            sum += n;
        }
        self.items.clear();
        self.items.resize(sum as usize, Window::default());
        for v in voters {
            let Some((win, (bx0, bx1, by0, by1))) = placed(cells, v, w, h) else {
                continue;
            };
            for by in by0..=by1 {
                for next in &mut self.start[by * bins_x + bx0..=by * bins_x + bx1] {
                    self.items[*next as usize] = win;
                    *next += 1;
                }
            }
        }
        // The placing pass advanced each start to the next bin's: shift back by one bin.
        for b in (1..self.start.len()).rev() {
            self.start[b] = self.start[b - 1];
        }
        self.start[0] = 0;
    }

    /// The flattened maximum at `(x, y)` and its cell, `None` if no vote lands there (the
    /// pixel is not touched).
    // Casts: x, y are image points (non-negative, < 2^14).
    #[allow(clippy::cast_sign_loss)]
    pub fn eval(&mut self, cells: &CellTable, x: i32, y: i32) -> Option<(u32, u8)> {
        if self.start.len() < 2 {
            return None;
        }
        if (u32::MAX >> 8) - self.epoch < self.step {
            self.keys.fill(0);
            self.epoch = 1;
        }
        let base = self.epoch << 8;
        let b = (y as usize >> BIN_SHIFT) * self.bins_x + (x as usize >> BIN_SHIFT);
        let (s, e) = (self.start[b] as usize, self.start[b + 1] as usize);
        // Keys indexed by rank: a byte index needs no bounds check in a 256-key array.
        let Ok(keys) = <&mut [u32; 256]>::try_from(&mut self.keys[..]) else {
            return None;
        };
        let mut best = 0u32;
        for win in &self.items[s..e] {
            for &rank in cells.ranks_at(win, x, y) {
                let slot = &mut keys[usize::from(rank)];
                let key = (*slot).max(base | u32::from(rank)) + 256;
                *slot = key;
                best = best.max(key);
            }
        }
        let epoch = self.epoch;
        self.epoch += self.step;
        (best != 0).then(|| ((best >> 8) - epoch, 255 - (best & 255) as u8))
    }

    pub fn heap_bytes(&self) -> usize {
        self.start.capacity() * 4
            + self.items.capacity() * size_of::<Window>()
            + self.keys.capacity() * 4
    }
}

/// A voter's mask box and the bins it covers, `None` for an empty layer or a box outside the
/// image.
fn placed(
    cells: &CellTable,
    v: &Voter,
    w: usize,
    h: usize,
) -> Option<(Window, (usize, usize, usize, usize))> {
    let win = cells.window(v.t as usize, v.x, v.y)?;
    Some((win, bin_range(&win, w, h)?))
}

/// The bins covered by a mask box clipped to the image, `None` if it misses the image.
// Casts: window sides ≤ mask width ≤ 1023 and image sides ≤ 2^14 fit i32; coordinates are clamped
// to the image before they become bins.
#[allow(
    clippy::cast_possible_truncation,
    clippy::cast_sign_loss,
    clippy::cast_possible_wrap
)]
fn bin_range(win: &Window, w: usize, h: usize) -> Option<(usize, usize, usize, usize)> {
    let (x0, x1) = (
        win.x0.max(0),
        (win.x0 + win.width as i32 - 1).min(w as i32 - 1),
    );
    let (y0, y1) = (
        win.y0.max(0),
        (win.y0 + win.height as i32 - 1).min(h as i32 - 1),
    );
    if x0 > x1 || y0 > y1 {
        return None;
    }
    let bin = |c: i32| c as usize >> BIN_SHIFT;
    Some((bin(x0), bin(x1), bin(y0), bin(y1)))
}
