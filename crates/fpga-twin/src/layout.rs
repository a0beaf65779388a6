// SPDX-License-Identifier: MIT OR Apache-2.0
//! Scene layout: one grid cell per drone (so drones never cross), Lissajous motion inside it.

use crate::frame::{HEIGHT, WIDTH};
use crate::rng::Rng;

/// One drone's motion: a Lissajous curve around (cx, cy), t in frames.
#[derive(Debug, Clone)]
pub(crate) struct Drone {
    cx: f64,
    cy: f64,
    ax: f64,
    ay: f64,
    wx: f64,
    wy: f64,
    phx: f64,
    phy: f64,
}

impl Drone {
    /// Centre at time `t` (frames).
    pub(crate) fn position(&self, t: f64) -> (f64, f64) {
        (
            self.cx + self.ax * (self.wx * t + self.phx).sin(),
            self.cy + self.ay * (self.wy * t + self.phy).sin(),
        )
    }
}

/// Cells (x0, y0, x1, y1) of a grid with at least `n` cells shaped like the image, first `n`.
pub(crate) fn grid(n: usize) -> Vec<(f64, f64, f64, f64)> {
    if n == 0 {
        return Vec::new();
    }
    #[allow(clippy::cast_precision_loss)]
    let want = (n as f64 * WIDTH as f64 / HEIGHT as f64).sqrt().ceil();
    // `want` is a small positive integer (n ≤ 16).
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let cols = (want as usize).clamp(1, n);
    let rows = n.div_ceil(cols);
    #[allow(clippy::cast_precision_loss)]
    let (cw, ch) = (WIDTH as f64 / cols as f64, HEIGHT as f64 / rows as f64);
    (0..n)
        .map(|k| {
            #[allow(clippy::cast_precision_loss)]
            let (c, r) = ((k % cols) as f64, (k / cols) as f64);
            (c * cw, r * ch, (c + 1.0) * cw, (r + 1.0) * ch)
        })
        .collect()
}

/// A drone whose LEDs (within `r` of its centre) stay inside its cell with a 6 px margin.
pub(crate) fn place_drone(
    cell: &(f64, f64, f64, f64),
    r: f64,
    max_speed: f64,
    rng: &mut Rng,
) -> Drone {
    let (x0, y0, x1, y1) = *cell;
    let margin = r + 6.0;
    let half_w = ((x1 - x0) / 2.0 - margin).max(0.0);
    let half_h = ((y1 - y0) / 2.0 - margin).max(0.0);
    let ax = half_w * rng.range(0.3, 0.9);
    let ay = half_h * rng.range(0.3, 0.9);
    // Speed along x is at most ax·wx; split the speed budget between the axes.
    let wx = if ax > 0.0 {
        rng.range(0.4, 0.7) * max_speed / ax
    } else {
        0.0
    };
    let wy = if ay > 0.0 {
        rng.range(0.4, 0.7) * max_speed / ay
    } else {
        0.0
    };
    Drone {
        cx: (x0 + x1) / 2.0 + rng.range(-1.0, 1.0) * (half_w - ax),
        cy: (y0 + y1) / 2.0 + rng.range(-1.0, 1.0) * (half_h - ay),
        ax,
        ay,
        wx,
        wy,
        phx: rng.range(0.0, std::f64::consts::TAU),
        phy: rng.range(0.0, std::f64::consts::TAU),
    }
}

/// Fisher–Yates shuffle.
pub(crate) fn shuffle(v: &mut [usize], rng: &mut Rng) {
    for i in (1..v.len()).rev() {
        #[allow(clippy::cast_possible_truncation)]
        let j = rng.below(i as u64 + 1) as usize;
        v.swap(i, j);
    }
}
