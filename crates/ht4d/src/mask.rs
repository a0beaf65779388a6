// SPDX-License-Identifier: MIT OR Apache-2.0
//! Hough voting masks, one layer per point age (ht4d-reference §4).
//!
//! A point of age `t` at `(px, py)` votes for every cell `(px+dx, py+dy, z)` of layer `t`. The
//! displacement `(dx, dy)` is the motion over `t` frames: its direction selects yaw bins, its
//! length divided by `t` selects pitch (speed) bins. Each box cell's vote set is therefore a
//! product of a yaw set and a pitch set.

use crate::config::Config;
use crate::tables::{ang_diff, Tables};

/// One vote target relative to the voting point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct MaskEntry {
    /// Row offset (kept first so the derived order is row-major).
    pub dy: i16,
    /// Column offset.
    pub dx: i16,
    /// Cell index `z = P·yaw + pitch`.
    pub z: u8,
}

/// The bounding box of one layer's entries: `dx` in `dx0..=dx1`, `dy` in `dy0..=dy1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Extent {
    /// Smallest column offset.
    pub dx0: i32,
    /// Largest column offset.
    pub dx1: i32,
    /// Smallest row offset.
    pub dy0: i32,
    /// Largest row offset.
    pub dy1: i32,
}

impl Extent {
    fn of(layer: &[MaskEntry]) -> Option<Self> {
        let first = layer.first()?;
        let mut e = Self {
            dx0: first.dx.into(),
            dx1: first.dx.into(),
            dy0: first.dy.into(),
            dy1: first.dy.into(),
        };
        for m in layer {
            e.dx0 = e.dx0.min(m.dx.into());
            e.dx1 = e.dx1.max(m.dx.into());
            e.dy0 = e.dy0.min(m.dy.into());
            e.dy1 = e.dy1.max(m.dy.into());
        }
        Some(e)
    }
}

/// The masks of every layer 0..M−1, entries in row-major order (dy, then dx, then z).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Masks {
    layers: Vec<Vec<MaskEntry>>,
    /// Per layer, the bounding box of its entries (derived from `layers`).
    extents: Vec<Option<Extent>>,
}

impl Masks {
    /// Build the masks for `config` exactly as the reference does.
    // Casts: mask offsets |dx|, |dy| ≤ center < mask width ≤ 1023 (fit i16/i32), cell indices <
    // 256 (fit u8); the f64→f32 narrowing of radius and angle is the reference's float type.
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_possible_wrap
    )]
    pub fn new(config: &Config, tables: &Tables) -> Self {
        let p = config.params();
        let c = tables.center as i32;
        let w = tables.mask_width as i32;
        // Per box cell: the float radius and angle, the way the reference stores them.
        let mut cells = Vec::with_capacity((w * w) as usize);
        for oy in -c..=c {
            for ox in -c..=c {
                let r = if ox == 0 && oy == 0 {
                    1.0f32
                } else {
                    (f64::from(ox * ox + oy * oy)).sqrt() as f32
                };
                let a = f64::from(oy).atan2(f64::from(ox)) as f32;
                cells.push((ox, oy, r, a));
            }
        }
        let inv_tan: Vec<f64> = tables.pitch_vals.iter().map(|v| 1.0 / v.tan()).collect();
        let half_window = 0.75 * tables.yaw_div;
        let mut layers = Vec::with_capacity(p.accumulator_length);
        for i in 0..p.accumulator_length {
            let mut entries = Vec::new();
            let reach = (i as u64 * u64::from(p.max_pixel_shift)) as f32;
            let mut pitches = Vec::with_capacity(p.pitch_steps);
            for &(ox, oy, r, a) in &cells {
                if r > reach {
                    continue;
                }
                let (lo, hi) = (f64::from(r.ceil()), f64::from(r.floor()));
                pitches.clear();
                pitches.extend((0..p.pitch_steps).filter(|&j| {
                    let rc = inv_tan[j] * i as f64;
                    lo >= rc - 1.0 && hi <= rc + 1.0
                }));
                if pitches.is_empty() {
                    continue;
                }
                let near = ox.abs() <= 1 && oy.abs() <= 1;
                for (q, &yaw) in tables.yaw_vals.iter().enumerate() {
                    if near || ang_diff(f64::from(a), yaw).abs() < half_window {
                        for &j in &pitches {
                            let z = (p.pitch_steps * q + j) as u8;
                            entries.push(MaskEntry {
                                dy: oy as i16,
                                dx: ox as i16,
                                z,
                            });
                        }
                    }
                }
            }
            entries.sort_unstable();
            layers.push(entries);
        }
        let extents = layers.iter().map(|l| Extent::of(l)).collect();
        Self { layers, extents }
    }

    /// Entries of layer `t` (point age), row-major.
    pub fn layer(&self, t: usize) -> &[MaskEntry] {
        &self.layers[t]
    }

    /// The bounding box of layer `t`'s entries, `None` for an empty layer (layer 0).
    pub fn extent(&self, t: usize) -> Option<Extent> {
        self.extents[t]
    }

    /// Number of layers (= M).
    pub fn len(&self) -> usize {
        self.layers.len()
    }

    /// Never true for a valid configuration (M ≥ 2); present for API completeness.
    pub fn is_empty(&self) -> bool {
        self.layers.is_empty()
    }

    /// Total number of entries over all layers.
    pub fn total_entries(&self) -> usize {
        self.layers.iter().map(Vec::len).sum()
    }

    /// Heap bytes held by the masks.
    pub fn heap_bytes(&self) -> usize {
        self.layers
            .iter()
            .map(|l| l.capacity() * size_of::<MaskEntry>())
            .sum::<usize>()
            + self.layers.capacity() * size_of::<Vec<MaskEntry>>()
            + self.extents.capacity() * size_of::<Option<Extent>>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Params;

    fn masks(p: Params, len: usize) -> Masks {
        let c = Config::new(p, vec![vec![true; len]]).unwrap();
        Masks::new(&c, &Tables::new(&c))
    }

    #[test]
    fn fpga_mask_sizes() {
        let m = masks(Params::default(), 14);
        let sizes: Vec<usize> = (0..m.len()).map(|t| m.layer(t).len()).collect();
        assert_eq!(
            sizes,
            [0, 1824, 2080, 2852, 3648, 4500, 5308, 6172, 7032, 7916, 8760, 9808, 10532, 11348]
        );
    }

    #[test]
    fn default_mask_sizes_are_clipped_to_the_box() {
        let p = Params {
            accumulator_length: 23,
            yaw_steps: 8,
            max_pixel_shift: 1,
            ..Params::default()
        };
        let m = masks(p, 24);
        let sizes: Vec<usize> = (0..m.len()).map(|t| m.layer(t).len()).collect();
        assert_eq!(
            sizes,
            [
                0, 640, 1184, 1236, 1280, 1416, 1628, 1736, 1888, 2160, 2288, 2724, 2748, 2896,
                3092, 3352, 3576, 3716, 4060, 4268, 4444, 4776, 5196
            ]
        );
        let c = 21;
        assert!(m
            .layer(22)
            .iter()
            .all(|e| e.dx.abs() <= c && e.dy.abs() <= c));
    }

    #[test]
    fn quirk_layer_zero_is_empty() {
        let m = masks(Params::default(), 14);
        assert!(m.layer(0).is_empty());
    }

    #[test]
    fn quirk_exact_boundary_excludes_ceil_three() {
        // P=16, S=4, i=3, j=10: rc evaluates to 4.000000000000001, so cells with ceil(r) = 3
        // (r in (2, 3]) are not in pitch bin 10 of layer 3.
        let m = masks(Params::default(), 14);
        let bad = m.layer(3).iter().any(|e| {
            let r = f64::from(e.dx * e.dx + e.dy * e.dy).sqrt() as f32;
            usize::from(e.z) % 16 == 10 && r.ceil() == 3.0
        });
        assert!(!bad);
    }

    #[test]
    fn entries_are_unique_and_sorted() {
        let m = masks(Params::default(), 14);
        for t in 0..m.len() {
            assert!(m.layer(t).windows(2).all(|w| w[0] < w[1]));
        }
    }
}
