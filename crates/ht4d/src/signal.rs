// SPDX-License-Identifier: MIT OR Apache-2.0
//! Blink-signal retrieval for one origin (ht4d-reference §9).
//!
//! Given the origin and the (pitch, yaw) cell read at it, every accumulator point that lies
//! where a marker with that speed and direction would have been `t` frames ago is accepted;
//! outliers far from the average motion line are culled; the signal bit of age `t` is whether any
//! point of that frame survived. Shared by both engines: it only reads the accumulator.

use std::f64::consts::PI;

use crate::accumulator::Accumulator;
use crate::result::Signal;
use crate::tables::{ang_diff, Tables};
use crate::Point;

/// What retrieval found for one origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Retrieval {
    /// The signal (empty if nothing was accepted).
    pub signal: Signal,
    /// Average yaw of the surviving displacements.
    pub yaw: Option<f64>,
    /// Average pitch: atan2(mean age, mean radius) of the survivors.
    pub pitch: Option<f64>,
    /// Every accepted point was culled.
    pub all_culled: bool,
}

#[derive(Debug, Clone, Copy)]
struct Accepted {
    dx: i32,
    dy: i32,
    /// Truncated radius.
    radius: i32,
    t: usize,
}

/// Reusable scratch space for retrieval (no allocation once warmed up).
#[derive(Debug, Clone, Default)]
pub struct Retriever {
    accepted: Vec<Accepted>,
}

/// `atan2` of the component means, each rounded half to even to an int (OpenCV saturate cast).
// Casts: float → int `as` saturates, which is OpenCV's saturate cast the reference specifies.
#[allow(clippy::cast_possible_truncation)]
fn ang_mean(sum_x: i64, sum_y: i64, n: usize) -> f64 {
    let mx = (sum_x as f64 / n as f64).round_ties_even() as i32;
    let my = (sum_y as f64 / n as f64).round_ties_even() as i32;
    f64::from(my).atan2(f64::from(mx))
}

impl Retriever {
    /// Retrieve the signal at `origin`, using cell index `z0` (`P·yaw + pitch`).
    // Casts: float → int `as` truncates and saturates, the reference's C conversion; radii are
    // bounded by the mask (≤ 1023).
    #[allow(clippy::cast_possible_truncation)]
    pub fn retrieve(
        &mut self,
        acc: &Accumulator,
        tables: &Tables,
        reasonable_radius: u32,
        origin: Point,
        z0: u8,
    ) -> Retrieval {
        let steps = tables.pitch_vals.len();
        let (pi, qi) = (usize::from(z0) % steps, usize::from(z0) / steps);
        let yaw_expected = tables.yaw_vals[qi] - PI;
        let mut count = [0i32; 64];
        let mut cot_sum = 0.0f64;
        self.accepted.clear();
        for (t, frame) in acc.frames().enumerate() {
            let tf = t as f64;
            let rmin = (tables.cot_set_min[pi] * tf).floor() - 1.0;
            let rmax = (tables.cot_set_max[pi] * tf).ceil() + 1.0;
            // Squared distances that surely round outside [rmin, rmax]: the square root is
            // correctly rounded, hence monotonic and exact at the integers `rmax + 1` and
            // `rmin − 1`, so these points would fail the test below. Most points are far from
            // the origin, and this skips their square root and rounding (a library call on
            // the Cortex-A9). NaN bounds skip nothing.
            // As integers: d2 < 2^29 (points lie inside the image, sides at most 16 384), so
            // `d2 > far2` is `d2 > ⌊far2⌋` and `d2 < near2` is `d2 < ⌈near2⌉`; bounds past
            // i32 saturate. `near2` is never NaN; a NaN `far2` gets bounds that skip nothing.
            let far2 = (rmax + 1.0) * (rmax + 1.0);
            let near2 = if rmin >= 1.0 {
                (rmin - 1.0) * (rmin - 1.0)
            } else {
                -1.0
            };
            let (far2_i, near2_i) = if far2.is_nan() {
                (i32::MAX, i32::MIN)
            } else {
                (far2.floor() as i32, near2.ceil() as i32)
            };
            for p in frame {
                let (dx, dy) = (p.x - origin.x, p.y - origin.y);
                let d2 = dx * dx + dy * dy;
                if d2 > far2_i || d2 < near2_i {
                    continue;
                }
                let d2 = f64::from(d2);
                let r = d2.sqrt();
                let rr = r.round();
                if rr < rmin || rr > rmax {
                    continue;
                }
                // Quirk 3: signed components, so anything up-left of the origin bypasses the
                // direction test.
                let close = dx.max(dy) <= 4;
                if !close {
                    let yaw = f64::from(dy).atan2(f64::from(dx));
                    if ang_diff(yaw, yaw_expected).abs() > tables.yaw_div {
                        continue;
                    }
                }
                self.accepted.push(Accepted {
                    dx,
                    dy,
                    radius: r as i32,
                    t,
                });
                cot_sum += r / if t == 0 { 1.0 } else { tf };
                count[t] += 1;
            }
        }
        let n = self.accepted.len();
        if n == 0 {
            return Retrieval {
                signal: Signal::default(),
                yaw: None,
                pitch: None,
                all_culled: false,
            };
        }
        let (yaw0, _) = self.means();
        let avg_cot = cot_sum / n as f64;
        let (c, s) = (yaw0.cos(), yaw0.sin());
        let limit = f64::from(reasonable_radius);
        self.accepted.retain(|u| {
            let tf = u.t as f64;
            let ex = ((c * avg_cot) * tf) as i32;
            let ey = ((s * avg_cot) * tf) as i32;
            let (ddx, ddy) = (f64::from(ex - u.dx), f64::from(ey - u.dy));
            let outlier = (ddx * ddx + ddy * ddy).sqrt().floor() > limit;
            if outlier {
                count[u.t] -= 1;
            }
            !outlier
        });
        let by_age = (0..acc.len())
            .filter(|&t| count[t] > 0)
            .fold(0u64, |a, t| a | 1 << t);
        let signal = Signal::from_ages(by_age, acc.len());
        if self.accepted.is_empty() {
            return Retrieval {
                signal,
                yaw: None,
                pitch: None,
                all_culled: true,
            };
        }
        let (yaw, pitch) = self.means();
        Retrieval {
            signal,
            yaw: Some(yaw),
            pitch: Some(pitch),
            all_culled: false,
        }
    }

    /// `(angMean(A), angMean(B))` over the current accepted list (non-empty).
    // Casts: frame ages t < M ≤ 64.
    #[allow(clippy::cast_possible_wrap)]
    fn means(&self) -> (f64, f64) {
        let n = self.accepted.len();
        let (mut ax, mut ay, mut br, mut bt) = (0i64, 0i64, 0i64, 0i64);
        for u in &self.accepted {
            ax += i64::from(u.dx);
            ay += i64::from(u.dy);
            br += i64::from(u.radius);
            bt += u.t as i64;
        }
        (ang_mean(ax, ay, n), ang_mean(br, bt, n))
    }

    /// Heap bytes held by the scratch space.
    pub fn heap_bytes(&self) -> usize {
        self.accepted.capacity() * size_of::<Accepted>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Config, Params};

    fn setup() -> (Tables, Accumulator) {
        let c = Config::new(Params::default(), vec![vec![true; 14]]).unwrap();
        (Tables::new(&c), Accumulator::new(14))
    }

    #[test]
    fn visible_origin_keeps_its_newest_bit() {
        let (tables, mut acc) = setup();
        acc.push(&[]);
        acc.push(&[Point { x: 10, y: 10 }]);
        let r = Retriever::default().retrieve(&acc, &tables, 6, Point { x: 10, y: 10 }, 0);
        assert_eq!(r.signal.to_string(), "01");
        assert_eq!(
            (r.yaw, r.pitch, r.all_culled),
            (Some(0.0), Some(0.0), false)
        );
    }

    #[test]
    fn quirk_signed_close_bypass() {
        // Yaw bin 0 expects older points to the left (+x motion). A point far up-left has
        // max(dx, dy) ≤ 4 and bypasses the direction test; one far down-right does not.
        let (tables, mut acc) = setup();
        // pitch bin 0 (fastest): at t=1 radius 3..5 accepted.
        acc.push(&[Point { x: 100, y: 104 }, Point { x: 97, y: 97 }]);
        acc.push(&[Point { x: 100, y: 100 }]);
        let r = Retriever::default().retrieve(&acc, &tables, 100, Point { x: 100, y: 100 }, 0);
        // (0, 4): md = 4 bypasses; (-3, -3): md = -3 bypasses. Both accepted at t = 1.
        assert_eq!(r.signal.to_string(), "11");
        let mut acc2 = Accumulator::new(14);
        acc2.push(&[Point { x: 100, y: 105 }]);
        acc2.push(&[Point { x: 100, y: 100 }]);
        let r2 = Retriever::default().retrieve(&acc2, &tables, 100, Point { x: 100, y: 100 }, 0);
        // (0, 5): md = 5, direction +π/2 vs expected −π: rejected.
        assert_eq!(r2.signal.to_string(), "01");
    }

    #[test]
    fn nothing_accepted_gives_an_empty_signal() {
        let (tables, mut acc) = setup();
        acc.push(&[Point { x: 700, y: 400 }]);
        let r = Retriever::default().retrieve(&acc, &tables, 6, Point { x: 10, y: 10 }, 0);
        assert!(r.signal.is_empty());
        assert_eq!((r.yaw, r.pitch, r.all_culled), (None, None, false));
    }

    #[test]
    fn ang_mean_rounds_half_to_even() {
        // mean x = 2.5 → 2, mean y = 0.5 → 0.
        assert_eq!(ang_mean(5, 1, 2), 0.0f64.atan2(2.0));
        // mean y = 1.5 → 2.
        assert_eq!(ang_mean(0, 3, 2), 2.0f64.atan2(0.0));
    }
}
