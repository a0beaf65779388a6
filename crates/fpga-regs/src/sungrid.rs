// SPDX-License-Identifier: MIT OR Apache-2.0
//! A bucket grid over sun points so the sun filter of post-processing does not compare every
//! marker with every sun point (a sun disc yields thousands of sun words per frame).
//!
//! Cells are `distance` pixels square. Two points closer than `distance` differ by less than
//! `distance` in x and in y, so they lie in the same or adjacent cells: checking the 3×3 cells
//! around a marker is exact.

use crate::postprocess::Point;

/// Sun points bucketed by cell (compressed rows: `start[c]..start[c + 1]` indexes `points`).
#[derive(Debug, Clone, Default)]
pub(crate) struct SunGrid {
    cell: u16,
    cols: usize,
    rows: usize,
    start: Vec<usize>,
    points: Vec<Point>,
}

impl SunGrid {
    fn cell_of(&self, p: Point) -> (usize, usize) {
        (usize::from(p.x / self.cell), usize::from(p.y / self.cell))
    }

    /// Rebuild for `sun` (all inside `width` × `height`) and cells of `distance` px.
    pub(crate) fn build(&mut self, sun: &[Point], distance: u32, width: u16, height: u16) {
        // A distance beyond the image means one cell covers everything.
        self.cell = u16::try_from(distance.max(1)).unwrap_or(u16::MAX);
        self.cols = usize::from(width.div_ceil(self.cell));
        self.rows = usize::from(height.div_ceil(self.cell));
        self.start.clear();
        self.start.resize(self.cols * self.rows + 1, 0);
        for &p in sun {
            let (cx, cy) = self.cell_of(p);
            self.start[cy * self.cols + cx + 1] += 1;
        }
        for c in 1..self.start.len() {
            self.start[c] += self.start[c - 1];
        }
        self.points.clear();
        self.points.resize(sun.len(), Point { x: 0, y: 0 });
        // `start[c]` doubles as the fill cursor of cell c, then is restored below.
        for &p in sun {
            let (cx, cy) = self.cell_of(p);
            let slot = &mut self.start[cy * self.cols + cx];
            self.points[*slot] = p;
            *slot += 1;
        }
        for c in (1..self.start.len()).rev() {
            self.start[c] = self.start[c - 1];
        }
        self.start[0] = 0;
    }

    /// Whether any sun point is closer than `distance` (the one given to `build`) to `p`.
    pub(crate) fn any_closer(&self, p: Point, distance: u32) -> bool {
        let (cx, cy) = self.cell_of(p);
        let (x0, x1) = (cx.saturating_sub(1), (cx + 1).min(self.cols - 1));
        let (y0, y1) = (cy.saturating_sub(1), (cy + 1).min(self.rows - 1));
        (y0..=y1).any(|y| {
            let (a, b) = (
                self.start[y * self.cols + x0],
                self.start[y * self.cols + x1 + 1],
            );
            self.points[a..b]
                .iter()
                .any(|&s| p.closer_than(s, distance))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_agrees_with_brute_force() {
        let mut seed = 0x9E37_79B9u32;
        let mut next = |n: u32| {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            u16::try_from(seed % n).unwrap()
        };
        let mut grid = SunGrid::default();
        for (distance, count) in [(8, 300), (25, 50), (1, 500), (2000, 10), (8, 0)] {
            let sun: Vec<Point> = (0..count)
                .map(|_| Point {
                    x: next(752),
                    y: next(480),
                })
                .collect();
            grid.build(&sun, distance, 752, 480);
            for _ in 0..2000 {
                let p = Point {
                    x: next(752),
                    y: next(480),
                };
                let brute = sun.iter().any(|&s| p.closer_than(s, distance));
                assert_eq!(grid.any_closer(p, distance), brute, "{p:?} d={distance}");
            }
        }
    }

    #[test]
    fn border_cells_and_exact_distance() {
        let mut grid = SunGrid::default();
        grid.build(
            &[Point { x: 751, y: 479 }, Point { x: 0, y: 0 }],
            8,
            752,
            480,
        );
        assert!(grid.any_closer(Point { x: 745, y: 475 }, 8)); // 6.7 px
        assert!(!grid.any_closer(Point { x: 743, y: 479 }, 8)); // exactly 8 px
        assert!(grid.any_closer(Point { x: 3, y: 3 }, 8));
        assert!(!grid.any_closer(Point { x: 400, y: 240 }, 8));
    }
}
