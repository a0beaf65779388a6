// SPDX-License-Identifier: MIT OR Apache-2.0
//! The masks indexed by box cell: the cells `z` that a point of age `t` votes for at
//! displacement `(dx, dy)`, found in O(1).

use crate::mask::{Extent, Masks};

/// A voter's mask box placed in the image: pixels `x0..x0 + width`, `y0..y0 + height`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct Window {
    pub x0: i32,
    pub y0: i32,
    pub width: u32,
    pub height: u32,
    first_cell: u32,
}

/// One layer's box cells in row-major order, as a window into [`CellTable`]'s CSR arrays.
#[derive(Debug, Clone, Copy)]
struct LayerBox {
    extent: Extent,
    width: i32,
    first_cell: u32,
}

/// Per layer and box cell, the ranks `255 − z` of the cells `z` of its votes (the probe's keys
/// order by rank, so storing ranks saves a subtraction per vote).
#[derive(Debug, Clone)]
pub(crate) struct CellTable {
    layers: Vec<Option<LayerBox>>,
    /// CSR over every layer's box cells: the ranks of cell `k`'s votes are
    /// `ranks[starts[k]..starts[k + 1]]`.
    starts: Vec<u32>,
    ranks: Vec<u8>,
}

impl CellTable {
    // Casts: the rank table holds at most M × mask width² ≤ 64 × 1023² < 2^27 entries.
    #[allow(clippy::cast_possible_truncation)]
    pub fn new(masks: &Masks) -> Self {
        let mut layers = Vec::with_capacity(masks.len());
        let mut starts = vec![0u32];
        let mut ranks = Vec::with_capacity(masks.total_entries());
        for t in 0..masks.len() {
            let layer = masks.layer(t);
            let Some(extent) = masks.extent(t) else {
                layers.push(None);
                continue;
            };
            let width = extent.dx1 - extent.dx0 + 1;
            layers.push(Some(LayerBox {
                extent,
                width,
                first_cell: (starts.len() - 1) as u32,
            }));
            // Entries are sorted by (dy, dx, z): walk the box in the same order.
            let mut e = layer.iter().peekable();
            for dy in extent.dy0..=extent.dy1 {
                for dx in extent.dx0..=extent.dx1 {
                    while let Some(m) =
                        e.next_if(|m| i32::from(m.dy) == dy && i32::from(m.dx) == dx)
                    {
                        ranks.push(255 - m.z);
                    }
                    starts.push(ranks.len() as u32);
                }
            }
        }
        Self {
            layers,
            starts,
            ranks,
        }
    }

    /// The mask box of a point of age `t` at `(x, y)`, placed in the image, `None` for an
    /// empty layer.
    // Casts: window sides are within the mask (≤ 1023, extent dy1 ≥ dy0).
    #[allow(clippy::cast_sign_loss)]
    pub fn window(&self, t: usize, x: i32, y: i32) -> Option<Window> {
        let b = self.layers[t]?;
        Some(Window {
            x0: x + b.extent.dx0,
            y0: y + b.extent.dy0,
            width: b.width as u32,
            height: (b.extent.dy1 - b.extent.dy0 + 1) as u32,
            first_cell: b.first_cell,
        })
    }

    /// The ranks `255 − z` of the cells `z` that the point of `win` votes for at pixel
    /// `(x, y)` (empty outside its box).
    #[inline]
    // Casts: u, v reinterpret the offsets as unsigned on purpose: a point left of/above the window
    // wraps to a huge value that the bound check below rejects.
    #[allow(clippy::cast_sign_loss)]
    pub fn ranks_at(&self, win: &Window, x: i32, y: i32) -> &[u8] {
        // Unsigned compares: left of / above the box wraps to a large offset.
        let (u, v) = (x.wrapping_sub(win.x0) as u32, y.wrapping_sub(win.y0) as u32);
        if u >= win.width || v >= win.height {
            return &[];
        }
        let k = (win.first_cell + v * win.width + u) as usize;
        match (self.starts.get(k), self.starts.get(k + 1)) {
            (Some(&s), Some(&e)) => self.ranks.get(s as usize..e as usize).unwrap_or(&[]),
            _ => &[],
        }
    }

    pub fn heap_bytes(&self) -> usize {
        self.layers.capacity() * size_of::<Option<LayerBox>>()
            + self.starts.capacity() * 4
            + self.ranks.capacity()
    }
}
