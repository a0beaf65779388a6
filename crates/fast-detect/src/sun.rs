// SPDX-License-Identifier: MIT OR Apache-2.0
//! Sun clustering (fast-reference §5) and the sun filter of markers (§6).
//!
//! Distances are compared on exact integer squares: for an integer squared distance `d2`,
//! `sqrt(d2) < r` holds exactly when `d2 < r * r`, so no floating point is needed to reproduce
//! the reference's double comparisons.

use crate::detector::Point;

/// A sun pixel joins a cluster whose centroid is closer than this.
pub const CLUSTER_RADIUS: i64 = 20;
/// A marker closer than this to a sun point is removed.
pub const FILTER_RADIUS: i64 = 25;

fn dist2(a: Point, b: Point) -> i64 {
    let dx = i64::from(a.x) - i64::from(b.x);
    let dy = i64::from(a.y) - i64::from(b.y);
    dx * dx + dy * dy
}

#[derive(Debug, Clone, Copy)]
struct Cluster {
    sum_x: u64,
    sum_y: u64,
    count: u64,
    /// The centroid, cached: sun discs send thousands of pixels past every cluster, and the
    /// Cortex-A9 has no hardware divider.
    centroid: Point,
}

impl Cluster {
    fn new(p: Point) -> Self {
        Self {
            sum_x: p.x.into(),
            sum_y: p.y.into(),
            count: 1,
            centroid: p,
        }
    }

    fn add(&mut self, p: Point) {
        self.sum_x += u64::from(p.x);
        self.sum_y += u64::from(p.y);
        self.count += 1;
        // Truncating division, as the reference; the centroid of in-image points fits u16.
        self.centroid = Point {
            x: (self.sum_x / self.count) as u16,
            y: (self.sum_y / self.count) as u16,
        };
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
        let r2 = CLUSTER_RADIUS * CLUSTER_RADIUS;
        match self.clusters.iter_mut().find(|c| dist2(p, c.centroid) < r2) {
            Some(c) => c.add(p),
            None => self.clusters.push(Cluster::new(p)),
        }
    }

    /// The sun points: each cluster's current centroid, in creation order.
    ///
    /// The reference updates its sun-point list entry whenever a cluster grows; the final list
    /// is therefore the clusters' final centroids.
    pub fn points_into(&self, out: &mut Vec<Point>) {
        out.extend(self.clusters.iter().map(|c| c.centroid));
    }
}

/// Append to `out` the markers that are at least 25 px from every sun point, in order.
pub fn filter_markers(markers: &[Point], sun_points: &[Point], out: &mut Vec<Point>) {
    let r2 = FILTER_RADIUS * FILTER_RADIUS;
    out.extend(
        markers
            .iter()
            .copied()
            .filter(|&m| sun_points.iter().all(|&s| dist2(m, s) >= r2)),
    );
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
    fn filter_is_strict_at_25_px() {
        let sun = [p(100, 100)];
        let markers = [p(115, 120), p(114, 120), p(300, 300)]; // 25.0, 24.4, far
        let mut out = Vec::new();
        filter_markers(&markers, &sun, &mut out);
        assert_eq!(out, vec![p(115, 120), p(300, 300)]);
    }
}
