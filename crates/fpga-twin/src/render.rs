// SPDX-License-Identifier: MIT OR Apache-2.0
//! Drawing primitives of the scene generator: Gaussian LED blobs, soft-edged saturated discs,
//! background with sensor noise, clipped and rounded to mono8 like the reference vectors.

use crate::frame::{Frame, FRAME_BYTES, HEIGHT, WIDTH};
use crate::rng::Rng;

/// A floating-point accumulation canvas of one frame.
#[derive(Debug, Clone)]
pub struct Canvas {
    acc: Vec<f32>,
}

impl Canvas {
    /// A canvas filled with `level` plus per-pixel normal noise of standard deviation `sigma`.
    pub fn background(level: f32, sigma: f32, rng: &mut Rng) -> Self {
        let acc = (0..FRAME_BYTES)
            .map(|_| level + sigma * rng.approx_normal())
            .collect();
        Self { acc }
    }

    /// Add a Gaussian blob `amp · exp(−r²/2σ²)` centred at (x, y); pixel centres are at integer
    /// coordinates. Drawn out to 4σ, where the blob is below 0.04 % of its amplitude.
    pub fn add_gaussian(&mut self, x: f64, y: f64, sigma: f64, amp: f64) {
        if sigma <= 0.0 || amp == 0.0 {
            return;
        }
        let reach = (4.0 * sigma).ceil();
        let inv = 1.0 / (2.0 * sigma * sigma);
        for py in window(y, reach, HEIGHT) {
            let dy = f64::from(py) - y;
            for px in window(x, reach, WIDTH) {
                let dx = f64::from(px) - x;
                let v = amp * (-(dx * dx + dy * dy) * inv).exp();
                // The blob value is far inside f32's range; f32 keeps the canvas small.
                #[allow(clippy::cast_possible_truncation)]
                let v = v as f32;
                self.acc[idx(px, py)] += v;
            }
        }
    }

    /// Draw a disc of `value` with radius `radius` and a linear soft edge `edge` pixels wide,
    /// blended with `max` (a saturated sun does not add to what is behind it).
    pub fn draw_disc(&mut self, x: f64, y: f64, radius: f64, edge: f64, value: f64) {
        let reach = (radius + edge).ceil() + 1.0;
        for py in window(y, reach, HEIGHT) {
            let dy = f64::from(py) - y;
            for px in window(x, reach, WIDTH) {
                let dx = f64::from(px) - x;
                let r = (dx * dx + dy * dy).sqrt();
                let k = if r <= radius {
                    1.0
                } else if edge > 0.0 && r < radius + edge {
                    1.0 - (r - radius) / edge
                } else {
                    continue;
                };
                let cell = &mut self.acc[idx(px, py)];
                #[allow(clippy::cast_possible_truncation)]
                let v = (value * k) as f32;
                *cell = cell.max(v);
            }
        }
    }

    /// Clip to 0..=255 and round to the nearest integer.
    pub fn finish(self) -> Frame {
        let pixels = self
            .acc
            .into_iter()
            .map(|v| {
                // Clamped into 0..=255 first, so the cast cannot truncate or wrap.
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                let p = v.clamp(0.0, 255.0).round() as u8;
                p
            })
            .collect();
        Frame::new(pixels).expect("canvas has exactly one frame of pixels")
    }
}

fn idx(x: u32, y: u32) -> usize {
    y as usize * WIDTH + x as usize
}

/// Integer pixel coordinates within `reach` of `c`, clipped to `0..limit`.
fn window(c: f64, reach: f64, limit: usize) -> std::ops::Range<u32> {
    #[allow(clippy::cast_precision_loss)]
    let hi_limit = limit as f64;
    let lo = (c - reach).floor().clamp(0.0, hi_limit);
    let hi = ((c + reach).floor() + 1.0).clamp(0.0, hi_limit);
    // Both ends are clamped into 0..=limit (≤ 752), so the casts are exact.
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let r = (lo as u32)..(hi as u32);
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_peak_and_falloff() {
        let mut c = Canvas::background(10.0, 0.0, &mut Rng::new(1));
        c.add_gaussian(100.0, 50.0, 1.0, 200.0);
        let f = c.finish();
        assert_eq!(f.at(100, 50), 210);
        // exp(-1/2) · 200 + 10 = 131.3
        assert_eq!(f.at(101, 50), 131);
        assert_eq!(f.at(100, 60), 10);
    }

    #[test]
    fn blobs_clip_at_borders_and_saturate() {
        let mut c = Canvas::background(0.0, 0.0, &mut Rng::new(1));
        c.add_gaussian(0.0, 0.0, 1.5, 400.0);
        c.add_gaussian(-50.0, 900.0, 1.5, 400.0);
        let f = c.finish();
        assert_eq!(f.at(0, 0), 255);
    }

    #[test]
    fn disc_is_flat_with_a_soft_edge() {
        let mut c = Canvas::background(12.0, 0.0, &mut Rng::new(1));
        c.draw_disc(300.0, 200.0, 10.0, 4.0, 255.0);
        let f = c.finish();
        assert_eq!(f.at(300, 200), 255);
        assert_eq!(f.at(310, 200), 255);
        assert_eq!(f.at(312, 200), 128);
        assert_eq!(f.at(315, 200), 12);
    }

    #[test]
    fn noise_has_the_requested_spread() {
        let f = Canvas::background(100.0, 3.0, &mut Rng::new(5)).finish();
        let n = f.pixels().len() as f64;
        let mean = f.pixels().iter().map(|&p| f64::from(p)).sum::<f64>() / n;
        let var = f
            .pixels()
            .iter()
            .map(|&p| (f64::from(p) - mean).powi(2))
            .sum::<f64>()
            / n;
        assert!((mean - 100.0).abs() < 0.1, "mean {mean}");
        // Rounding adds 1/12 to the variance.
        assert!((var - 9.083).abs() < 0.3, "variance {var}");
    }
}
