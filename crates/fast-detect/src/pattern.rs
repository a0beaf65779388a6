// SPDX-License-Identifier: MIT OR Apache-2.0
//! The sampling patterns of the detector (fast-reference §2), in their exact order.
//!
//! The order matters: ring order decides early exits and sun counting, interior order decides
//! which of several equally bright pixels becomes the peak.

/// Radius-3 ring, 16 points (dx, dy).
#[rustfmt::skip]
pub const RING3: [(i32, i32); 16] = [
    (0, -3), (0, 3), (3, 0), (-3, 0), (2, -2), (-2, 2), (-2, -2), (2, 2),
    (-1, -3), (1, 3), (3, -1), (-3, 1), (1, -3), (-1, 3), (3, 1), (-3, -1),
];

/// Radius-4 ring, 24 points (dx, dy).
#[rustfmt::skip]
pub const RING4: [(i32, i32); 24] = [
    (0, -4), (0, 4), (4, 0), (-4, 0), (3, -3), (-3, 3), (-3, -3), (3, 3),
    (-1, -4), (1, 4), (4, -1), (-4, 1), (1, -4), (-1, 4), (4, 1), (-4, -1),
    (-2, -4), (2, 4), (4, -2), (-4, 2), (2, -4), (-2, 4), (4, 2), (-4, -2),
];

/// Interior set used for peak selection and marking: the lower half of the radius-4
/// neighbourhood, row by row (23 points).
#[rustfmt::skip]
pub const INTERIOR: [(i32, i32); 23] = [
    (0, 0), (1, 0), (2, 0), (3, 0),
    (-3, 1), (-2, 1), (-1, 1), (0, 1), (1, 1), (2, 1), (3, 1),
    (-3, 2), (-2, 2), (-1, 2), (0, 2), (1, 2), (2, 2), (3, 2),
    (-2, 3), (-1, 3), (0, 3), (1, 3), (2, 3),
];

/// Flat index offsets (`dy * width + dx`) of a pattern for an image `width` pixels wide.
#[allow(clippy::cast_possible_wrap)] // widths are at most 1023 (checked by the detector)
pub fn flat<const N: usize>(pattern: &[(i32, i32); N], width: usize) -> [isize; N] {
    // Widths are checked by the detector to fit comfortably in isize.
    let w = width as isize;
    pattern.map(|(dx, dy)| dy as isize * w + dx as isize)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn rings_have_the_right_radius_and_no_duplicates() {
        let r3: HashSet<_> = RING3.iter().collect();
        let r4: HashSet<_> = RING4.iter().collect();
        assert_eq!((r3.len(), r4.len()), (16, 24));
        // Digital circles: squared radii within [r^2 - 1, r^2 + r].
        assert!(RING3
            .iter()
            .all(|&(x, y)| (8..=12).contains(&(x * x + y * y))));
        assert!(RING4
            .iter()
            .all(|&(x, y)| (15..=20).contains(&(x * x + y * y))));
    }

    #[test]
    fn interior_is_the_lower_half_row_by_row() {
        assert_eq!(INTERIOR.iter().collect::<HashSet<_>>().len(), 23);
        assert!(INTERIOR
            .windows(2)
            .all(|w| (w[0].1, w[0].0) < (w[1].1, w[1].0)));
        assert_eq!(INTERIOR[0], (0, 0));
    }

    #[test]
    fn flat_offsets() {
        assert_eq!(flat(&[(1, 0), (0, 1), (-1, -1)], 10), [1, 10, -11]);
    }
}
