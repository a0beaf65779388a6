// SPDX-License-Identifier: MIT OR Apache-2.0
//! Sun clustering (fast-reference §5) and the sun filter of markers (§6).
//!
//! Distances are compared on exact integer squares: for an integer squared distance `d2`,
//! `sqrt(d2) < r` holds exactly when `d2 < r * r`, so no floating point is needed to reproduce
//! the reference's double comparisons.

use crate::detector::Point;

/// A sun pixel joins a cluster whose centroid is closer than this.
pub const CLUSTER_RADIUS: u16 = 20;
/// A marker closer than this to a sun point is removed.
pub const FILTER_RADIUS: u16 = 25;

/// Whether `a` is closer than `r` to `b`. The per-axis test first rejects most pairs cheaply
/// (sun discs send thousands of pixels past every cluster) and bounds the squares to < 2r².
fn closer_than(a: Point, b: Point, r: u16) -> bool {
    let (dx, dy) = (a.x.abs_diff(b.x), a.y.abs_diff(b.y));
    dx < r && dy < r && u32::from(dx).pow(2) + u32::from(dy).pow(2) < u32::from(r).pow(2)
}

/// One coordinate of a cluster: the sum of its pixels' coordinates kept as
/// `quotient · count + remainder` (0 ≤ remainder < count), so the truncated centroid
/// (`quotient`) is updated without a division (the Cortex-A9 has no hardware divider).
#[derive(Debug, Clone, Copy)]
struct Axis {
    quotient: i64,
    remainder: i64,
}

impl Axis {
    fn new(v: u16) -> Self {
        Self {
            quotient: v.into(),
            remainder: 0,
        }
    }

    /// Add `v` to a cluster that now has `count` members. `v` is within 20 of the old centroid
    /// (the cluster radius), so the loops below run at most a few times.
    fn add(&mut self, v: u16, count: i64) {
        // New sum − quotient·count = remainder + v − quotient.
        let mut t = self.remainder + i64::from(v) - self.quotient;
        while t >= count {
            t -= count;
            self.quotient += 1;
        }
        while t < 0 {
            t += count;
            self.quotient -= 1;
        }
        self.remainder = t;
    }
}

#[derive(Debug, Clone, Copy)]
struct Cluster {
    x: Axis,
    y: Axis,
    count: i64,
}

impl Cluster {
    fn new(p: Point) -> Self {
        Self {
            x: Axis::new(p.x),
            y: Axis::new(p.y),
            count: 1,
        }
    }

    fn add(&mut self, p: Point) {
        self.count += 1;
        self.x.add(p.x, self.count);
        self.y.add(p.y, self.count);
    }

    /// The truncated centroid (sum div count); it lies inside the image, so it fits u16.
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)] // a centroid of image pixels is a non-negative coordinate below 1024
    fn centroid(&self) -> Point {
        Point {
            x: self.x.quotient as u16,
            y: self.y.quotient as u16,
        }
    }
}

/// The sun clusters of one frame, in creation order.
#[derive(Debug, Clone, Default)]
pub struct SunClusters {
    clusters: Vec<Cluster>,
}

impl SunClusters {
    /// Forget all clusters.
    pub fn clear(&mut self) {
        self.clusters.clear();
    }

    /// Add a sun pixel: to the first cluster whose centroid is closer than 20 px, else to a new
    /// cluster.
    pub fn add(&mut self, p: Point) {
        match self
            .clusters
            .iter_mut()
            .find(|c| closer_than(p, c.centroid(), CLUSTER_RADIUS))
        {
            Some(c) => c.add(p),
            None => self.clusters.push(Cluster::new(p)),
        }
    }

    /// The sun points: each cluster's current centroid, in creation order.
    ///
    /// The reference updates its sun-point list entry whenever a cluster grows; the final list
    /// is therefore the clusters' final centroids.
    pub fn points_into(&self, out: &mut Vec<Point>) {
        out.extend(self.clusters.iter().map(Cluster::centroid));
    }
}

/// Append to `out` the markers that are at least 25 px from every sun point, in order.
pub fn filter_markers(markers: &[Point], sun_points: &[Point], out: &mut Vec<Point>) {
    let far = |m: Point| !sun_points.iter().any(|&s| closer_than(m, s, FILTER_RADIUS));
    out.extend(markers.iter().copied().filter(|&m| far(m)));
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: u16, y: u16) -> Point {
        Point { x, y }
    }

    #[test]
    fn clusters_grow_and_centroids_truncate() {
        let mut c = SunClusters::default();
        c.add(p(100, 100));
        c.add(p(101, 100)); // centroid (100.5 -> 100, 100)
        c.add(p(119, 100)); // 19 px from (100,100): joins; centroid (320/3 = 106, 100)
        c.add(p(126, 100)); // 20 px from (106,100): not < 20 -> new cluster
        let mut out = Vec::new();
        c.points_into(&mut out);
        assert_eq!(out, vec![p(106, 100), p(126, 100)]);
    }

    #[test]
    fn division_free_centroid_equals_truncating_division() {
        // Random walks of points within 20 px of the running centroid, as clustering feeds it.
        let mut seed = 7u32;
        for _ in 0..200 {
            let mut c = Cluster::new(p(300, 200));
            let (mut sx, mut sy, mut n) = (300u64, 200u64, 1u64);
            for _ in 0..300 {
                seed = seed.wrapping_mul(1_103_515_245).wrapping_add(12345);
                let cen = c.centroid();
                let dx = (seed >> 16) % 39;
                let dy = (seed >> 8) % 39;
                let q = p(cen.x + dx as u16 - 19, cen.y + dy as u16 - 19);
                c.add(q);
                sx += u64::from(q.x);
                sy += u64::from(q.y);
                n += 1;
                assert_eq!(c.centroid(), p((sx / n) as u16, (sy / n) as u16));
            }
        }
    }

    #[test]
    fn first_close_cluster_wins() {
        let mut c = SunClusters::default();
        c.add(p(100, 100));
        c.add(p(130, 100));
        c.add(p(115, 100)); // 15 px from both: the older cluster takes it
        let mut out = Vec::new();
        c.points_into(&mut out);
        assert_eq!(out, vec![p(107, 100), p(130, 100)]);
    }

    #[test]
    fn closer_than_is_exact_and_handles_far_points() {
        for (dx, dy) in [
            (0u16, 0u16),
            (19, 0),
            (20, 0),
            (12, 16),
            (14, 14),
            (15, 14),
            (65535, 3),
        ] {
            let (a, b) = (p(0, 0), p(dx, dy));
            let exact = (f64::from(dx).hypot(f64::from(dy))) < 20.0;
            assert_eq!(closer_than(a, b, 20), exact, "({dx}, {dy})");
            assert_eq!(closer_than(b, a, 20), exact, "({dx}, {dy}) swapped");
        }
    }

    #[test]
    fn filter_is_strict_at_25_px() {
        let sun = [p(100, 100)];
        let markers = [p(115, 120), p(114, 120), p(300, 300)]; // 25.0, 24.4, far
        let mut out = Vec::new();
        filter_markers(&markers, &sun, &mut out);
        assert_eq!(out, vec![p(115, 120), p(300, 300)]);
    }
}
