// SPDX-License-Identifier: MIT OR Apache-2.0
//! A deliberately literal transcription of fast-reference §3–6 (every bounds check, a full
//! check-mark clear, floating-point distances), used only as a test oracle for the optimised
//! [`crate::Detector`] on random images.

use crate::detector::{Detections, Point};
use crate::pattern::{INTERIOR, RING3, RING4};
use crate::DetectorConfig;

struct Image<'a> {
    px: &'a [u8],
    w: i32,
    h: i32,
}

impl Image<'_> {
    fn at(&self, x: i32, y: i32) -> i32 {
        i32::from(self.px[(y * self.w + x) as usize])
    }
    fn inside(&self, x: i32, y: i32) -> bool {
        x >= 0 && y >= 0 && x < self.w && y < self.h
    }
}

/// Run the reference algorithm literally.
pub fn detect(
    cfg: &DetectorConfig,
    px: &[u8],
    w: usize,
    h: usize,
    mask: Option<&[u8]>,
) -> Detections {
    let img = Image {
        px,
        w: w as i32,
        h: h as i32,
    };
    let mut check = vec![false; w * h];
    let mut markers = Vec::new();
    let mut sun_points: Vec<(i32, i32)> = Vec::new();
    let mut clusters: Vec<(i64, i64, i64)> = Vec::new();
    let t = i32::from(cfg.threshold);
    let td = i32::from(cfg.threshold_diff);
    let ts = i32::from(cfg.threshold_sun);
    for j in 0..img.h {
        for i in 0..img.w {
            let idx = (j * img.w + i) as usize;
            if mask.is_some_and(|m| m[idx] == 0) || check[idx] {
                continue;
            }
            let v = img.at(i, j);
            if v <= t {
                continue;
            }
            let mut sun_candidate = v > ts;
            let mut sun_count = 0;
            let mut accepted = false;
            for ring in [&RING3[..], &RING4[..]] {
                accepted = true;
                sun_count = 0;
                for &(dx, dy) in ring {
                    let (x, y) = (i + dx, j + dy);
                    if !img.inside(x, y) {
                        accepted = false;
                        break;
                    }
                    if v - img.at(x, y) < td {
                        accepted = false;
                        if !sun_candidate {
                            break;
                        }
                        sun_count += 1;
                    } else {
                        sun_candidate = false;
                    }
                }
                if accepted {
                    break;
                }
            }
            if accepted {
                let (mut best, mut peak) = (0, (i, j));
                for &(dx, dy) in &INTERIOR {
                    let (x, y) = (i + dx, j + dy);
                    if !img.inside(x, y) || check[(y * img.w + x) as usize] {
                        continue;
                    }
                    if img.at(x, y) > best {
                        best = img.at(x, y);
                        peak = (x, y);
                    }
                    check[(y * img.w + x) as usize] = true;
                }
                markers.push(peak);
            } else if sun_candidate && sun_count == 24 {
                let mut found = false;
                for (k, c) in clusters.iter_mut().enumerate() {
                    let (cx, cy) = (c.0 / c.2, c.1 / c.2);
                    let d = (((i as i64 - cx).pow(2) + (j as i64 - cy).pow(2)) as f64).sqrt();
                    if d < 20.0 {
                        *c = (c.0 + i64::from(i), c.1 + i64::from(j), c.2 + 1);
                        sun_points[k] = ((c.0 / c.2) as i32, (c.1 / c.2) as i32);
                        found = true;
                        break;
                    }
                }
                if !found {
                    clusters.push((i64::from(i), i64::from(j), 1));
                    sun_points.push((i, j));
                }
            }
        }
    }
    let near = |m: (i32, i32)| {
        sun_points
            .iter()
            .any(|s| f64::from((m.0 - s.0).pow(2) + (m.1 - s.1).pow(2)).sqrt() < 25.0)
    };
    let pt = |(x, y): (i32, i32)| Point {
        x: x as u16,
        y: y as u16,
    };
    let points: Vec<Point> = markers
        .iter()
        .copied()
        .filter(|&m| !near(m))
        .map(pt)
        .collect();
    Detections {
        published: points.len() <= cfg.max_markers,
        points,
        sun_points: sun_points.into_iter().map(pt).collect(),
        raw_markers: markers.into_iter().map(pt).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Detector;

    /// xorshift32: deterministic test images without a dependency.
    struct Rng(u32);
    impl Rng {
        fn next(&mut self) -> u32 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 17;
            self.0 ^= self.0 << 5;
            self.0
        }
        fn below(&mut self, n: u32) -> u32 {
            self.next() % n
        }
    }

    /// Background noise, Gaussian-ish blobs, plateaus and discs near and across the borders.
    fn scene(rng: &mut Rng, w: usize, h: usize) -> Vec<u8> {
        let mut img: Vec<u8> = (0..w * h).map(|_| 5 + rng.below(20) as u8).collect();
        for _ in 0..rng.below(60) {
            let (cx, cy) = (rng.below(w as u32) as i32, rng.below(h as u32) as i32);
            let big = rng.below(8) == 0;
            let r = 1 + rng.below(if big { 30 } else { 4 }) as i32;
            let peak = 120 + rng.below(136) as i32;
            let flat = rng.below(3) == 0;
            for y in (cy - r).max(0)..(cy + r + 1).min(h as i32) {
                for x in (cx - r).max(0)..(cx + r + 1).min(w as i32) {
                    let d2 = (x - cx).pow(2) + (y - cy).pow(2);
                    if d2 > r * r {
                        continue;
                    }
                    let v = if flat {
                        peak
                    } else {
                        peak - d2 * peak / (r * r + 1)
                    };
                    let k = y as usize * w + x as usize;
                    img[k] = img[k].max(v.clamp(0, 255) as u8);
                }
            }
        }
        img
    }

    #[test]
    fn optimised_detector_matches_the_literal_reference_on_random_scenes() {
        let mut rng = Rng(0x1234_5678);
        let (mut markers, mut suns, mut filtered) = (0, 0, 0);
        let sizes = [(752, 480), (97, 61), (33, 9), (8, 8), (40, 41)];
        for round in 0..60 {
            let (w, h) = sizes[round % sizes.len()];
            let img = scene(&mut rng, w, h);
            let cfg = match round % 4 {
                0 => DetectorConfig::default(),
                1 => DetectorConfig::from_threshold(50),
                2 => DetectorConfig {
                    threshold_diff: 10,
                    ..DetectorConfig::from_threshold(120)
                },
                _ => DetectorConfig {
                    threshold_sun: 250,
                    ..DetectorConfig::from_threshold(90)
                },
            };
            let mask: Option<Vec<u8>> =
                (round % 3 == 0).then(|| (0..w * h).map(|k| u8::from(k % 7 != 0)).collect());
            let want = detect(&cfg, &img, w, h, mask.as_deref());
            let mut d = Detector::new(cfg, w, h).unwrap();
            // Run twice: the second run checks the check-mark reset between frames.
            let _ = d.detect(&img, mask.as_deref()).unwrap();
            let got = d.detect(&img, mask.as_deref()).unwrap();
            assert_eq!(got, want, "round {round} ({w}x{h})");
            // Both scan variants, whichever this target uses natively.
            for swar in [false, true] {
                let mut other = Detections::default();
                if swar {
                    d.detect_with::<true>(&img, mask.as_deref(), &mut other)
                        .unwrap();
                } else {
                    d.detect_with::<false>(&img, mask.as_deref(), &mut other)
                        .unwrap();
                }
                assert_eq!(other, want, "round {round} ({w}x{h}) swar={swar}");
            }
            markers += got.points.len();
            suns += got.sun_points.len();
            filtered += got.raw_markers.len() - got.points.len();
        }
        // The scenes must exercise every path, or the comparison proves little.
        assert!(
            markers > 200 && suns > 10 && filtered > 5,
            "{markers} {suns} {filtered}"
        );
    }
}
