// SPDX-License-Identifier: MIT OR Apache-2.0
//! Ring tests of sun candidates by minimum and maximum over fixed-size row windows.
//!
//! The reference walks a ring in a fixed order with early exits (fast-reference §4.5), but the
//! *outcome* does not depend on the order: the ring accepts iff every sample has
//! `v − p ≥ diff`, i.e. `v − max ≥ diff`; the sun flag survives iff it was set and every sample
//! has `v − p < diff`, i.e. `v − min < diff`; and `sun_count == 24` holds exactly when the flag
//! survived the whole radius-4 ring. (Early exits only skip samples once the ring has failed and
//! the flag is clear, when nothing can change any more.) For a sun candidate inside a sun disc
//! every sample is needed anyway, and reading them from `&[u8; 7]` / `&[u8; 9]` row windows at
//! constant positions avoids a bounds check per sample.

/// Minimum and maximum of the radius-3 ring around `idx` in an image `w` pixels wide, or `None`
/// if the ring leaves the buffer (never asked for by the detector).
#[inline(always)]
pub(crate) fn ring3(image: &[u8], idx: usize, w: usize) -> Option<(u8, u8)> {
    let top = idx.checked_sub(3 * w + 3)?;
    let row = |dy: usize| image.get(top + dy * w..)?.first_chunk::<7>();
    let (a, b, c, d, e, f, g) = (
        row(0)?,
        row(1)?,
        row(2)?,
        row(3)?,
        row(4)?,
        row(5)?,
        row(6)?,
    );
    Some(min_max(&[
        a[2], a[3], a[4], b[1], b[5], c[0], c[6], d[0], d[6], e[0], e[6], f[1], f[5], g[2], g[3],
        g[4],
    ]))
}

/// Minimum and maximum of the radius-4 ring around `idx`; see [`ring3`].
#[inline(always)]
pub(crate) fn ring4(image: &[u8], idx: usize, w: usize) -> Option<(u8, u8)> {
    let top = idx.checked_sub(4 * w + 4)?;
    let row = |dy: usize| image.get(top + dy * w..)?.first_chunk::<9>();
    let (a, b, c) = (row(0)?, row(1)?, row(2)?);
    let (d, e, f) = (row(3)?, row(4)?, row(5)?);
    let (g, h, k) = (row(6)?, row(7)?, row(8)?);
    Some(min_max(&[
        a[2], a[3], a[4], a[5], a[6], b[1], b[7], c[0], c[8], d[0], d[8], e[0], e[8], f[0], f[8],
        g[0], g[8], h[1], h[7], k[2], k[3], k[4], k[5], k[6],
    ]))
}

fn min_max<const N: usize>(s: &[u8; N]) -> (u8, u8) {
    s.iter()
        .fold((u8::MAX, u8::MIN), |(lo, hi), &p| (lo.min(p), hi.max(p)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pattern::{RING3, RING4};

    /// An image whose pixel values identify their position, so a wrong sample shows up.
    #[test]
    fn samples_are_exactly_the_rings() {
        let w = 11;
        let centre = (5, 5);
        for (ring, pts) in [(3, &RING3[..]), (4, &RING4[..])] {
            // Raise one ring point at a time to 255 / drop it to 0 and check max / min follow.
            for &(dx, dy) in pts {
                let mut img = vec![100u8; w * w];
                let k = ((centre.1 + dy) as usize) * w + (centre.0 + dx) as usize;
                let idx = centre.1 as usize * w + centre.0 as usize;
                img[k] = 255;
                let got = if ring == 3 {
                    ring3(&img, idx, w)
                } else {
                    ring4(&img, idx, w)
                };
                assert_eq!(got, Some((100, 255)), "ring {ring} ({dx}, {dy})");
                img[k] = 0;
                let got = if ring == 3 {
                    ring3(&img, idx, w)
                } else {
                    ring4(&img, idx, w)
                };
                assert_eq!(got, Some((0, 100)), "ring {ring} ({dx}, {dy})");
            }
            // Points off the ring (the centre, interior, outside) are never sampled.
            for y in 0..w as i32 {
                for x in 0..w as i32 {
                    let (dx, dy) = (x - centre.0, y - centre.1);
                    if pts.contains(&(dx, dy)) {
                        continue;
                    }
                    let mut img = vec![100u8; w * w];
                    img[y as usize * w + x as usize] = 255;
                    let idx = centre.1 as usize * w + centre.0 as usize;
                    let got = if ring == 3 {
                        ring3(&img, idx, w)
                    } else {
                        ring4(&img, idx, w)
                    };
                    assert_eq!(got, Some((100, 100)), "ring {ring} off-ring ({dx}, {dy})");
                }
            }
        }
    }

    #[test]
    fn rings_leaving_the_buffer_are_refused() {
        let img = vec![0u8; 100];
        assert_eq!(ring3(&img, 2 * 10 + 5, 10), None);
        assert_eq!(ring4(&img, 6 * 10 + 5, 10), None);
        assert!(ring3(&img, 5 * 10 + 5, 10).is_some());
    }
}
