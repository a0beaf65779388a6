// SPDX-License-Identifier: MIT OR Apache-2.0
//! The streaming FAST-like marker detector of the FPGA design, as a behavioural model.
//!
//! The hardware sees the frame once, as a pixel stream in raster order, and keeps only what a
//! 9×9 window needs (the thesis architecture):
//! - **line buffers**: the last 9 rows (rows `cy−4 ..= cy+4` around the window centre);
//! - **column LUTs**: when a 9-pixel column enters the window, the maximum and minimum of the
//!   pixels that each ring (radius 3 and 4) samples in that column are computed for every
//!   horizontal position the column will take (dx = −4..=4), so the ring tests at the centre
//!   reduce to combining nine precomputed max/min pairs instead of reading 40 pixels;
//! - **centre value** and **per-patch decisions** with the three threshold registers:
//!   marker ⇔ `v > marker` and a ring fully inside the image has `v − max ≥ diff`
//!   (radius 3, else radius 4); sun ⇔ `v > marker`, `v > sun`, the radius-4 ring is inside and
//!   `v − min < diff` over both rings (fast-reference §4.5 rewritten as max/min tests);
//! - **interior argmax**: the peak over the 23-pixel interior set (rows cy..cy+3), first
//!   strictly greatest in the reference order, excluding already-marked pixels;
//! - **duplicate filtering**: a 4-row bitmap of "already covered" marks (rows cy..cy+3); a
//!   centre covered by an earlier detection's interior is not reported again, and a detection
//!   marks its interior. This is the reference detector's `check` plane kept as line buffers.
//!
//! Output, one 32-bit word per detection in raster order of the triggering centre: markers
//! carry the **peak** position with the marker flag, sun pixels carry their own position with
//! the sun flag (the daemon clusters sun pixels and filters markers near suns). Because the
//! decisions and marks are the reference's, the words reproduce the software detector's marker
//! list exactly; see `docs/twin.md` for what the FPGA does not model (centre masks).
//!
//! The model evaluates the column LUT lazily — only for centres above the marker threshold —
//! because its result is a pure function of the column pixels and only such centres consume it;
//! the outputs are those of the eager hardware pipeline.

use fpga_regs::detection::Detection;
pub use fpga_regs::Thresholds;

use crate::frame::{Frame, HEIGHT, WIDTH};

/// Ring of radius 3 in the reference order (fast-reference §2).
const RING3: [(i32, i32); 16] = [
    (0, -3),
    (0, 3),
    (3, 0),
    (-3, 0),
    (2, -2),
    (-2, 2),
    (-2, -2),
    (2, 2),
    (-1, -3),
    (1, 3),
    (3, -1),
    (-3, 1),
    (1, -3),
    (-1, 3),
    (3, 1),
    (-3, -1),
];
/// Ring of radius 4 in the reference order (fast-reference §2).
const RING4: [(i32, i32); 24] = [
    (0, -4),
    (0, 4),
    (4, 0),
    (-4, 0),
    (3, -3),
    (-3, 3),
    (-3, -3),
    (3, 3),
    (-1, -4),
    (1, 4),
    (4, -1),
    (-4, 1),
    (1, -4),
    (-1, 4),
    (4, 1),
    (-4, -1),
    (-2, -4),
    (2, 4),
    (4, -2),
    (-4, 2),
    (2, -4),
    (-2, 4),
    (4, 2),
    (-4, -2),
];
/// Interior set (peak search and marking), row by row (fast-reference §2).
const INTERIOR: [(i32, i32); 23] = [
    (0, 0),
    (1, 0),
    (2, 0),
    (3, 0),
    (-3, 1),
    (-2, 1),
    (-1, 1),
    (0, 1),
    (1, 1),
    (2, 1),
    (3, 1),
    (-3, 2),
    (-2, 2),
    (-1, 2),
    (0, 2),
    (1, 2),
    (2, 2),
    (3, 2),
    (-2, 3),
    (-1, 3),
    (0, 3),
    (1, 3),
    (2, 3),
];

/// Counters of one frame, for status registers and tests.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FrameStats {
    /// Marker words emitted.
    pub markers: usize,
    /// Sun words emitted.
    pub suns: usize,
    /// Candidates (marker or sun decision true) dropped because already covered.
    pub duplicates: usize,
}

/// A frame coordinate as a detection-word field (frames are 752×480, far below 2^15).
fn coord(v: usize) -> u16 {
    u16::try_from(v).unwrap_or(u16::MAX)
}

/// Encode a detection of a frame pixel: cannot fail (coordinates fit 15 bits, one flag set).
fn word(d: Detection) -> u32 {
    d.encode()
        .expect("frame coordinates fit the 15-bit detection word fields")
}

/// Which dy offsets a ring samples in column dx, as a bit set over dy + 4.
const fn column_rows(ring: &[(i32, i32)], dx: i32) -> u16 {
    let mut set = 0u16;
    let mut k = 0;
    while k < ring.len() {
        if ring[k].0 == dx {
            set |= 1 << (ring[k].1 + 4);
        }
        k += 1;
    }
    set
}

/// The streaming detector: line buffers, mark buffers and output of one frame at a time.
#[derive(Debug, Clone)]
pub struct StreamingDetector {
    /// Line buffers: 9 rows, row r at index r % 9.
    lines: Vec<[u8; WIDTH]>,
    /// Mark buffers: 4 rows, row r at index r % 4.
    marks: [[bool; WIDTH]; 4],
    /// Per dx + 4: (ring-3 rows, ring-4 rows) as dy + 4 bit sets.
    rows: [(u16, u16); 9],
}

impl Default for StreamingDetector {
    fn default() -> Self {
        Self::new()
    }
}

impl StreamingDetector {
    /// A detector with empty buffers.
    pub fn new() -> Self {
        let mut rows = [(0, 0); 9];
        for (i, r) in rows.iter_mut().enumerate() {
            // i < 9
            #[allow(clippy::cast_possible_truncation, clippy::cast_possible_wrap)]
            let dx = i as i32 - 4;
            *r = (column_rows(&RING3, dx), column_rows(&RING4, dx));
        }
        Self {
            lines: vec![[0; WIDTH]; 9],
            marks: [[false; WIDTH]; 4],
            rows,
        }
    }

    /// Stream one frame through the detector and append its detection words to `out`
    /// (no terminating zero word; the DDR writer adds it).
    pub fn process(&mut self, frame: &Frame, th: Thresholds, out: &mut Vec<u32>) -> FrameStats {
        let mut stats = FrameStats::default();
        self.marks = [[false; WIDTH]; 4];
        // Rows enter one by one; the window centre trails the newest row by 4. Four blanking
        // rows after the frame flush the last centres (their ring rows are simply invalid).
        for y in 0..HEIGHT + 4 {
            if y < HEIGHT {
                let row = &frame.pixels()[y * WIDTH..(y + 1) * WIDTH];
                self.lines[y % 9].copy_from_slice(row);
            }
            if y >= 4 {
                let cy = y - 4;
                // Row cy+3 enters the mark window; its buffer held row cy−1.
                self.marks[(cy + 3) % 4] = [false; WIDTH];
                self.centre_row(cy, th, out, &mut stats);
            }
        }
        stats
    }

    fn px(&self, x: usize, y: usize) -> u8 {
        self.lines[y % 9][x]
    }

    fn centre_row(
        &mut self,
        cy: usize,
        th: Thresholds,
        out: &mut Vec<u32>,
        stats: &mut FrameStats,
    ) {
        let in3_y = (3..=HEIGHT - 4).contains(&cy);
        let in4_y = (4..=HEIGHT - 5).contains(&cy);
        for cx in 0..WIDTH {
            let v = self.px(cx, cy);
            if v <= th.marker || !in3_y || !(3..=WIDTH - 4).contains(&cx) {
                // Below threshold, or no ring fits: neither decision can be true.
                continue;
            }
            let in4 = in4_y && (4..=WIDTH - 5).contains(&cx);
            let (max3, min3, max4, min4) = self.ring_extrema(cx, cy, in4);
            let marker = i32::from(v) - i32::from(max3) >= i32::from(th.diff)
                || in4 && i32::from(v) - i32::from(max4) >= i32::from(th.diff);
            let sun = !marker
                && in4
                && v > th.sun
                && i32::from(v) - i32::from(min3.min(min4)) < i32::from(th.diff);
            if !marker && !sun {
                continue;
            }
            if self.marks[cy % 4][cx] {
                stats.duplicates += 1;
                continue;
            }
            if marker {
                let (px, py) = self.peak_and_mark(cx, cy);
                out.push(word(Detection::marker(coord(px), coord(py))));
                stats.markers += 1;
            } else {
                out.push(word(Detection::sun(coord(cx), coord(cy))));
                stats.suns += 1;
            }
        }
    }

    /// Combine the column LUT entries of the window around (cx, cy): for each column its entry
    /// for the position it holds (dx = d − 4).
    fn ring_extrema(&self, cx: usize, cy: usize, in4: bool) -> (u8, u8, u8, u8) {
        let (mut max3, mut min3, mut max4, mut min4) = (0u8, 255u8, 0u8, 255u8);
        let reach = if in4 { 4 } else { 3 };
        for d in 4 - reach..=4 + reach {
            let [a, b, c, e] = self.column_lut(cx + d - 4, cy, d);
            max3 = max3.max(a);
            min3 = min3.min(b);
            if in4 {
                max4 = max4.max(c);
                min4 = min4.min(e);
            }
        }
        (max3, min3, max4, min4)
    }

    /// The column LUT entry of column `x` at window position `d` (dx = d − 4) for a window
    /// centred on row `cy`: (ring-3 max, ring-3 min, ring-4 max, ring-4 min) over the rows the
    /// rings sample in that column; an empty set gives (0, 255). Only rings that fit the image
    /// are asked for, so every sampled row is inside it.
    fn column_lut(&self, x: usize, cy: usize, d: usize) -> [u8; 4] {
        let (r3, r4) = self.rows[d];
        let mut acc = [0u8, 255, 0, 255];
        for dy in 0..9usize {
            let bit = 1u16 << dy;
            if (r3 | r4) & bit == 0 || cy + dy < 4 || cy + dy - 4 >= HEIGHT {
                continue;
            }
            let p = self.px(x, cy + dy - 4);
            if r3 & bit != 0 {
                acc[0] = acc[0].max(p);
                acc[1] = acc[1].min(p);
            }
            if r4 & bit != 0 {
                acc[2] = acc[2].max(p);
                acc[3] = acc[3].min(p);
            }
        }
        acc
    }

    /// Interior argmax excluding marked pixels, marking every unmarked interior pixel.
    fn peak_and_mark(&mut self, cx: usize, cy: usize) -> (usize, usize) {
        let (mut best, mut peak) = (0u8, (cx, cy));
        for &(dx, dy) in &INTERIOR {
            let (Some(x), Some(y)) = (
                cx.checked_add_signed(dx as isize),
                cy.checked_add_signed(dy as isize),
            ) else {
                continue;
            };
            if x >= WIDTH || y >= HEIGHT || self.marks[y % 4][x] {
                continue;
            }
            let v = self.px(x, y);
            if v > best {
                best = v;
                peak = (x, y);
            }
            self.marks[y % 4][x] = true;
        }
        peak
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fpga_regs::detection::Kind;

    fn frame_with(points: &[(usize, usize, u8)]) -> Frame {
        let mut px = vec![10u8; WIDTH * HEIGHT];
        for &(x, y, v) in points {
            px[y * WIDTH + x] = v;
        }
        Frame::new(px).unwrap()
    }

    fn run(f: &Frame, th: Thresholds) -> (Vec<Detection>, FrameStats) {
        let mut out = Vec::new();
        let stats = StreamingDetector::new().process(f, th, &mut out);
        (
            out.iter().filter_map(|&w| Detection::decode(w)).collect(),
            stats,
        )
    }

    const TH: Thresholds = Thresholds {
        marker: 120,
        diff: 60,
        sun: 240,
    };

    #[test]
    fn column_lut_sets_cover_each_ring_exactly() {
        let det = StreamingDetector::new();
        let count = |pick: fn(&(u16, u16)) -> u16| {
            det.rows.iter().map(|r| pick(r).count_ones()).sum::<u32>()
        };
        assert_eq!(count(|r| r.0), 16);
        assert_eq!(count(|r| r.1), 24);
        // dx = ±3 samples rows −1..=1 of the radius-3 ring.
        assert_eq!(det.rows[1].0, 0b0_0011_1000);
    }

    #[test]
    fn a_spot_is_reported_at_its_interior_peak_once() {
        // Centre above threshold at (100, 50); a brighter pixel right below inside the interior.
        let f = frame_with(&[(100, 50, 200), (101, 51, 230), (100, 51, 190)]);
        let (d, stats) = run(&f, TH);
        assert_eq!(d, [Detection::marker(101, 51)]);
        // (100, 51) and (101, 51) pass too but are already covered: duplicate filtering.
        assert_eq!((stats.markers, stats.duplicates), (1, 2));
    }

    #[test]
    fn borders_and_thresholds_are_respected() {
        // x = 2 is too close for any ring; x = 3 fits the radius-3 ring only.
        let f = frame_with(&[(2, 100, 250), (3, 200, 250), (700, 300, 120)]);
        let (d, _) = run(&f, TH);
        assert_eq!(
            d,
            [Detection::marker(3, 200)],
            "120 is not above the marker threshold"
        );
    }

    #[test]
    fn a_flat_bright_disc_gives_sun_words_only() {
        let mut pts = Vec::new();
        for y in 190..=210 {
            for x in 290..=310 {
                pts.push((x, y, 250));
            }
        }
        let (d, stats) = run(&frame_with(&pts), TH);
        assert!(stats.suns > 0 && stats.markers == 0);
        assert!(d.iter().all(|w| w.kind == Kind::Sun));
        // Sun pixels need the whole radius-4 ring on the disc: 13×13 interior pixels.
        assert_eq!(stats.suns, 13 * 13);
        // The same disc is no sun below the sun threshold.
        let (_, dim) = run(&frame_with(&pts), Thresholds { sun: 250, ..TH });
        assert_eq!(dim.suns, 0);
    }

    #[test]
    fn state_does_not_leak_between_frames() {
        let a = frame_with(&[(100, 50, 200)]);
        let b = frame_with(&[(400, 300, 220)]);
        let mut det = StreamingDetector::new();
        let (mut wa, mut wb) = (Vec::new(), Vec::new());
        det.process(&a, TH, &mut wa);
        det.process(&b, TH, &mut wb);
        let fresh = run(&b, TH).0;
        let got: Vec<Detection> = wb.iter().filter_map(|&w| Detection::decode(w)).collect();
        assert_eq!(got, fresh);
    }
}
