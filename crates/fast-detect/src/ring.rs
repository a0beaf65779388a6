// SPDX-License-Identifier: MIT OR Apache-2.0
//! Ring tests by minimum and maximum, row by row, without per-sample bounds checks.
//!
//! The reference walks a ring in a fixed order with early exits (fast-reference §4.5), but its
//! *outcome* does not depend on the order: the ring accepts iff every sample satisfies
//! `v − p ≥ diff`, i.e. `v − max ≥ diff`; the sun flag survives iff it was set and every sample
//! satisfies `v − p < diff`, i.e. `v − min < diff`; and `sun_count == 24` holds exactly when the
//! flag survived the whole radius-4 ring. (Early exits only skip samples once the outcome is
//! fixed: they happen when the ring has failed and the flag is already clear.) So the detector
//! needs only each ring's minimum and maximum, which are computed here from fixed-size row
//! windows (`&[u8; 7]` / `&[u8; 9]`), so the compiler drops the bounds checks.

/// Radius-3 ring as (dy, columns within the 7-wide window starting at dx = −3).
pub(crate) const RING3_ROWS: [(isize, &[usize]); 7] = [
    (-3, &[2, 3, 4]),
    (-2, &[1, 5]),
    (-1, &[0, 6]),
    (0, &[0, 6]),
    (1, &[0, 6]),
    (2, &[1, 5]),
    (3, &[2, 3, 4]),
];

/// Radius-4 ring as (dy, columns within the 9-wide window starting at dx = −4).
pub(crate) const RING4_ROWS: [(isize, &[usize]); 9] = [
    (-4, &[2, 3, 4, 5, 6]),
    (-3, &[1, 7]),
    (-2, &[0, 8]),
    (-1, &[0, 8]),
    (0, &[0, 8]),
    (1, &[0, 8]),
    (2, &[0, 8]),
    (3, &[1, 7]),
    (4, &[2, 3, 4, 5, 6]),
];

/// Minimum and maximum of a ring around `idx` (row-major index in an image `width` wide), or
/// `None` if a window leaves the image (the detector never asks for such a ring).
#[inline(always)]
pub(crate) fn min_max<const N: usize>(
    image: &[u8],
    idx: usize,
    width: usize,
    rows: &[(isize, &[usize])],
) -> Option<(u8, u8)> {
    let half = N / 2;
    let (mut lo, mut hi) = (u8::MAX, u8::MIN);
    for &(dy, cols) in rows {
        let start = idx
            .checked_add_signed(dy * width as isize)?
            .checked_sub(half)?;
        let row: &[u8; N] = image.get(start..)?.first_chunk::<N>()?;
        for &c in cols {
            let p = row[c];
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    Some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pattern::{RING3, RING4};
    use std::collections::BTreeSet;

    fn expand(rows: &[(isize, &[usize])], half: isize) -> BTreeSet<(i32, i32)> {
        rows.iter()
            .flat_map(|&(dy, cols)| {
                cols.iter()
                    .map(move |&c| ((c as isize - half) as i32, dy as i32))
            })
            .collect()
    }

    #[test]
    fn row_tables_are_exactly_the_rings() {
        assert_eq!(expand(&RING3_ROWS, 3), RING3.iter().copied().collect());
        assert_eq!(expand(&RING4_ROWS, 4), RING4.iter().copied().collect());
        assert_eq!(RING3_ROWS.iter().map(|r| r.1.len()).sum::<usize>(), 16);
        assert_eq!(RING4_ROWS.iter().map(|r| r.1.len()).sum::<usize>(), 24);
    }

    #[test]
    fn min_max_reads_the_ring_and_refuses_to_leave_the_image() {
        let w = 12;
        let mut img: Vec<u8> = (0..w * 12).map(|k| (k % 200) as u8 + 20).collect();
        let c = 6 * w + 6;
        img[c - 3 * w] = 3; // (0, -3) on ring 3
        img[c + 3 * w + 1] = 250; // (1, 3) on ring 3
        img[c + 1] = 255; // inside the ring: ignored
        assert_eq!(min_max::<7>(&img, c, w, &RING3_ROWS), Some((3, 250)));
        let ring4: Vec<u8> = RING4
            .iter()
            .map(|&(x, y)| img[(6 + y) as usize * w + (6 + x) as usize])
            .collect();
        let want = (*ring4.iter().min().unwrap(), *ring4.iter().max().unwrap());
        assert_eq!(min_max::<9>(&img, c, w, &RING4_ROWS), Some(want));
        assert_eq!(min_max::<9>(&img, 2 * w + 6, w, &RING4_ROWS), None);
        assert_eq!(min_max::<9>(&img, 10 * w + 6, w, &RING4_ROWS), None);
    }
}
