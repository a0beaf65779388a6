// SPDX-License-Identifier: MIT OR Apache-2.0
//! What the daemon does with one slot of FPGA detection words: decode, merge markers, filter
//! markers near the sun. Pure code; the exact rules are [`SPEC_MARKDOWN`] (also rendered into
//! `docs/register-map.md`).
//!
//! No specification of the old FPGA ROS driver's merging exists, so the rules below are ours and
//! are the contract: the twin's tests and the daemon rely on them.

use crate::detection::{Detection, Kind};

/// The post-processing rules, as documentation (rendered into `docs/register-map.md`).
pub const SPEC_MARKDOWN: &str = "
## Detection post-processing (daemon)

Defined in `crates/fpga-regs/src/postprocess.rs`; parameters with their defaults:
`merge_distance` 5 px, `sun_distance` 8 px, `max_markers` 30, `max_sun_points` 6000,
`max_clusters` 256, `sun_cluster_radius` 0 (off), image 752×480. Distances compare exact
integer squares: points *a*, *b* are closer than *d* iff (ax−bx)² + (ay−by)² < d² (strict).

1. **Decode** the words of the slot in order up to the first zero word (or the slot end). A word
   is *malformed* — counted and ignored — if it has both flags or neither, or x ≥ width or
   y ≥ height. Marker words go to the candidate list, sun words to the sun list, both in word
   order. Sun words beyond the first `max_sun_points` are dropped (counted).
2. **Sun points.** With `sun_cluster_radius` 0 the sun points are the sun words themselves.
   Otherwise they are clustered exactly like the CPU reference (fast-reference §5): for each sun
   word, the first cluster whose truncated centroid (⌊Σx/n⌋, ⌊Σy/n⌋) is closer than the radius
   takes it, else it starts a new cluster; the sun points are the clusters' truncated centroids
   in creation order.
3. **Merge markers**, greedily in word order. Each cluster keeps Σx, Σy, n; its position is the
   centroid rounded half up, (⌊(Σx + ⌊n/2⌋)/n⌋, ⌊(Σy + ⌊n/2⌋)/n⌋). A candidate joins the
   first cluster (in creation order) whose current position is closer than `merge_distance`;
   otherwise it starts a new cluster — unless `max_clusters` clusters exist, in which case it is
   dropped (counted; this bounds the work on corrupted slots). `merge_distance` 0 disables
   merging (every candidate is its own cluster).
4. **Sun filter.** A cluster whose position is closer than `sun_distance` to any sun point is
   removed (counted). `sun_distance` 0 disables the filter.
5. **Limit.** The first `max_markers` remaining clusters, in creation order, are the frame's
   markers; the number cut off is reported (`markers_over_limit`).

Setting `merge_distance` 0, `sun_distance` 25, `sun_cluster_radius` 20 and no limits reproduces
the CPU reference's filtering of a list of peaks (fast-reference §5–6).
";

/// An image position.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Point {
    /// Column.
    pub x: u16,
    /// Row.
    pub y: u16,
}

impl Point {
    /// Whether `self` is closer than `distance` to `other` (strict, exact integer arithmetic).
    pub fn closer_than(self, other: Point, distance: u32) -> bool {
        let dx = i64::from(self.x) - i64::from(other.x);
        let dy = i64::from(self.y) - i64::from(other.y);
        dx * dx + dy * dy < i64::from(distance) * i64::from(distance)
    }
}

/// Errors of the post-processing configuration.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PostprocessError {
    /// The image size is zero or does not fit the 15-bit coordinates of a detection word.
    #[error("image size {width}x{height} is not within 1..=32767 in both directions")]
    BadImageSize {
        /// Width given.
        width: u16,
        /// Height given.
        height: u16,
    },
}

/// Parameters of [`PostProcessor`]; see [`SPEC_MARKDOWN`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PostConfig {
    /// Image width: words with x ≥ width are malformed.
    pub width: u16,
    /// Image height: words with y ≥ height are malformed.
    pub height: u16,
    /// Markers closer than this (px) are merged; 0 disables merging.
    pub merge_distance: u32,
    /// Markers closer than this (px) to a sun point are removed; 0 disables.
    pub sun_distance: u32,
    /// At most this many markers are reported.
    pub max_markers: usize,
    /// At most this many sun words are used.
    pub max_sun_points: usize,
    /// At most this many marker clusters are formed (work bound).
    pub max_clusters: usize,
    /// Cluster sun words like the CPU reference with this radius; 0 = use the words as they are.
    pub sun_cluster_radius: u32,
}

impl Default for PostConfig {
    #[allow(clippy::cast_possible_truncation)] // 752 and 480 fit u16
    fn default() -> Self {
        Self {
            width: crate::map::FRAME_WIDTH as u16,
            height: crate::map::FRAME_HEIGHT as u16,
            merge_distance: 5,
            sun_distance: 8,
            max_markers: 30,
            max_sun_points: 6000,
            max_clusters: 256,
            sun_cluster_radius: 0,
        }
    }
}

impl PostConfig {
    /// The CPU reference's filtering of a peak list (fast-reference §5–6): no merging, sun
    /// clusters of radius 20, markers within 25 px of a sun point removed, no limits.
    pub fn like_cpu_reference() -> Self {
        Self {
            merge_distance: 0,
            sun_distance: 25,
            sun_cluster_radius: 20,
            max_markers: usize::MAX,
            max_sun_points: usize::MAX,
            max_clusters: usize::MAX,
            ..Self::default()
        }
    }
}

/// Counters of one slot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PostStats {
    /// Words before the terminator.
    pub words: usize,
    /// Whether a terminator was found (false: the slot was full).
    pub terminated: bool,
    /// Malformed words (both/no flag, or outside the image).
    pub malformed: usize,
    /// Valid marker words.
    pub marker_words: usize,
    /// Valid sun words.
    pub sun_words: usize,
    /// Sun words beyond `max_sun_points`.
    pub sun_dropped: usize,
    /// Marker words that joined an existing cluster.
    pub merged: usize,
    /// Marker words dropped because `max_clusters` clusters existed.
    pub cluster_overflow: usize,
    /// Clusters removed by the sun filter.
    pub sun_filtered: usize,
    /// Markers beyond `max_markers`.
    pub markers_over_limit: usize,
}

/// Result of one slot.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct PostOutput {
    /// The frame's markers, in cluster creation order.
    pub markers: Vec<Point>,
    /// Sun points (words or cluster centroids), in order.
    pub sun_points: Vec<Point>,
    /// Counters.
    pub stats: PostStats,
}

#[derive(Debug, Clone, Copy)]
struct Sums {
    x: u64,
    y: u64,
    n: u64,
}

impl Sums {
    fn new(p: Point) -> Self {
        Self {
            x: p.x.into(),
            y: p.y.into(),
            n: 1,
        }
    }
    fn add(&mut self, p: Point) {
        self.x += u64::from(p.x);
        self.y += u64::from(p.y);
        self.n += 1;
    }
    // Centroids stay within the image, which fits u16, so the narrowing cannot lose bits.
    #[allow(clippy::cast_possible_truncation)]
    fn truncated(&self) -> Point {
        Point {
            x: (self.x / self.n) as u16,
            y: (self.y / self.n) as u16,
        }
    }
    #[allow(clippy::cast_possible_truncation)] // same bound as `truncated`
    fn rounded(&self) -> Point {
        let h = self.n / 2;
        Point {
            x: ((self.x + h) / self.n) as u16,
            y: ((self.y + h) / self.n) as u16,
        }
    }
}

/// Applies [`PostConfig`] to slots of detection words, reusing its buffers.
#[derive(Debug, Clone)]
pub struct PostProcessor {
    config: PostConfig,
    candidates: Vec<Point>,
    sun_raw: Vec<Point>,
    clusters: Vec<(Sums, Point)>,
    sun_clusters: Vec<Sums>,
    grid: crate::sungrid::SunGrid,
}

impl PostProcessor {
    /// A processor for `config`.
    pub fn new(config: PostConfig) -> Result<Self, PostprocessError> {
        let ok = |v: u16| (1..=crate::detection::COORD_MAX).contains(&v);
        if !ok(config.width) || !ok(config.height) {
            return Err(PostprocessError::BadImageSize {
                width: config.width,
                height: config.height,
            });
        }
        Ok(Self {
            config,
            candidates: Vec::new(),
            sun_raw: Vec::new(),
            clusters: Vec::new(),
            sun_clusters: Vec::new(),
            grid: crate::sungrid::SunGrid::default(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &PostConfig {
        &self.config
    }

    /// Process one slot.
    pub fn process(&mut self, words: &[u32]) -> PostOutput {
        let mut out = PostOutput::default();
        self.process_into(words, &mut out);
        out
    }

    /// Process one slot into `out` (its vectors are reused).
    pub fn process_into(&mut self, words: &[u32], out: &mut PostOutput) {
        out.markers.clear();
        out.sun_points.clear();
        out.stats = PostStats::default();
        self.decode(words, &mut out.stats);
        self.sun_points(&mut out.sun_points);
        self.merge(&mut out.stats);
        let c = self.config;
        let filter = c.sun_distance > 0 && !out.sun_points.is_empty();
        // The grid pays off only for many comparisons; both paths are exact.
        let use_grid = filter && out.sun_points.len() * self.clusters.len() > 4096;
        if use_grid {
            self.grid
                .build(&out.sun_points, c.sun_distance, c.width, c.height);
        }
        for &(_, pos) in &self.clusters {
            let near_sun = filter
                && if use_grid {
                    self.grid.any_closer(pos, c.sun_distance)
                } else {
                    out.sun_points
                        .iter()
                        .any(|&s| pos.closer_than(s, c.sun_distance))
                };
            if near_sun {
                out.stats.sun_filtered += 1;
            } else if out.markers.len() < c.max_markers {
                out.markers.push(pos);
            } else {
                out.stats.markers_over_limit += 1;
            }
        }
    }

    fn decode(&mut self, words: &[u32], stats: &mut PostStats) {
        self.candidates.clear();
        self.sun_raw.clear();
        let (w, h) = (self.config.width, self.config.height);
        for &word in words {
            let Some(d) = Detection::decode(word) else {
                stats.terminated = true;
                break;
            };
            stats.words += 1;
            let p = Point { x: d.x, y: d.y };
            match d.kind {
                _ if d.x >= w || d.y >= h => stats.malformed += 1,
                Kind::Marker => {
                    stats.marker_words += 1;
                    self.candidates.push(p);
                }
                Kind::Sun => {
                    stats.sun_words += 1;
                    if self.sun_raw.len() < self.config.max_sun_points {
                        self.sun_raw.push(p);
                    } else {
                        stats.sun_dropped += 1;
                    }
                }
                Kind::Both | Kind::Neither => stats.malformed += 1,
            }
        }
    }

    fn sun_points(&mut self, out: &mut Vec<Point>) {
        let r = self.config.sun_cluster_radius;
        if r == 0 {
            out.extend_from_slice(&self.sun_raw);
            return;
        }
        self.sun_clusters.clear();
        for &p in &self.sun_raw {
            // `out[i]` is cluster i's current truncated centroid: no division per comparison.
            match out.iter().position(|&c| p.closer_than(c, r)) {
                Some(i) => {
                    self.sun_clusters[i].add(p);
                    out[i] = self.sun_clusters[i].truncated();
                }
                None => {
                    self.sun_clusters.push(Sums::new(p));
                    out.push(p);
                }
            }
        }
    }

    fn merge(&mut self, stats: &mut PostStats) {
        self.clusters.clear();
        let (d, cap) = (self.config.merge_distance, self.config.max_clusters);
        for &p in &self.candidates {
            let hit = if d == 0 {
                None
            } else {
                self.clusters
                    .iter()
                    .position(|&(_, pos)| p.closer_than(pos, d))
            };
            match hit {
                Some(i) => {
                    let c = &mut self.clusters[i];
                    c.0.add(p);
                    c.1 = c.0.rounded();
                    stats.merged += 1;
                }
                None if self.clusters.len() < cap => self.clusters.push((Sums::new(p), p)),
                None => stats.cluster_overflow += 1,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(x: u16, y: u16) -> u32 {
        Detection::marker(x, y).encode().unwrap()
    }
    fn s(x: u16, y: u16) -> u32 {
        Detection::sun(x, y).encode().unwrap()
    }
    fn p(x: u16, y: u16) -> Point {
        Point { x, y }
    }
    fn run(config: PostConfig, words: &[u32]) -> PostOutput {
        PostProcessor::new(config).unwrap().process(words)
    }

    #[test]
    fn distance_is_strict() {
        assert!(p(0, 0).closer_than(p(3, 3), 5)); // 18 < 25
        assert!(!p(0, 0).closer_than(p(3, 4), 5)); // 25 is not < 25
        assert!(!p(0, 0).closer_than(p(0, 0), 0));
    }

    #[test]
    fn merging_is_greedy_in_word_order_with_rounded_centroids() {
        // (100,100) and (103,100) merge -> centroid (101.5,100) rounds to (102,100); (106,100)
        // is 4 px from it and joins too -> (309/3, 100) = (103,100).
        let out = run(
            PostConfig::default(),
            &[m(100, 100), m(103, 100), m(106, 100), 0],
        );
        assert_eq!(out.markers, vec![p(103, 100)]);
        assert_eq!(out.stats.merged, 2);
        // Order matters: 106 first, then 100 (6 px away: new cluster), then 103 joins the first
        // cluster (3 px from 106) -> (104.5 -> 105, 100) and (100, 100).
        let out = run(
            PostConfig::default(),
            &[m(106, 100), m(100, 100), m(103, 100)],
        );
        assert_eq!(out.markers, vec![p(105, 100), p(100, 100)]);
        assert!(!out.stats.terminated);
    }

    #[test]
    fn exactly_merge_distance_apart_stays_separate() {
        let out = run(PostConfig::default(), &[m(10, 10), m(13, 14), 0]);
        assert_eq!(out.markers, vec![p(10, 10), p(13, 14)]);
        let no_merge = PostConfig {
            merge_distance: 0,
            ..PostConfig::default()
        };
        assert_eq!(run(no_merge, &[m(10, 10), m(10, 10)]).markers.len(), 2);
    }

    #[test]
    fn sun_filter_removes_close_markers_only() {
        // Sun words may come before or after the markers they filter.
        let words = [
            m(50, 50),
            s(55, 55),
            m(200, 200),
            m(60, 50),
            s(400, 400),
            0,
            m(1, 1),
        ];
        let out = run(PostConfig::default(), &words);
        // (50,50) is 7.07 px from (55,55) -> removed; (60,50) is 7.07 px too -> removed.
        assert_eq!(out.markers, vec![p(200, 200)]);
        assert_eq!(out.sun_points, vec![p(55, 55), p(400, 400)]);
        assert_eq!(out.stats.sun_filtered, 2);
        assert_eq!(out.stats.words, 5);
        assert!(out.stats.terminated);
    }

    #[test]
    fn malformed_words_are_counted_and_ignored() {
        let both = m(5, 5) | crate::detection::SUN_FLAG;
        let neither = 5 | 5 << 15;
        let words = [both, neither, m(752, 10), m(10, 480), m(751, 479), 0];
        let out = run(PostConfig::default(), &words);
        assert_eq!(out.stats.malformed, 4);
        assert_eq!(out.markers, vec![p(751, 479)]);
    }

    #[test]
    fn limits_cap_markers_sun_points_and_clusters() {
        let words: Vec<u32> = (0..40).map(|i| m(10 + i * 10, 20)).collect();
        let out = run(PostConfig::default(), &words);
        assert_eq!(out.markers.len(), 30);
        assert_eq!(out.markers[29], p(300, 20));
        assert_eq!(out.stats.markers_over_limit, 10);
        let small = PostConfig {
            max_clusters: 4,
            max_sun_points: 2,
            ..PostConfig::default()
        };
        let mut words: Vec<u32> = (0..6).map(|i| m(10 + i * 10, 20)).collect();
        words.extend([s(700, 400), s(701, 400), s(702, 400)]);
        let out = run(small, &words);
        assert_eq!(out.markers.len(), 4);
        assert_eq!(out.stats.cluster_overflow, 2);
        assert_eq!(out.sun_points.len(), 2);
        assert_eq!(out.stats.sun_dropped, 1);
    }

    #[test]
    fn sun_clustering_matches_the_reference_rule() {
        // Reference §5: (10,10) starts a cluster; (29,10) is 19 px away -> joins, centroid
        // (39/2, 20/2) = (19,10) truncated; (39,10) is 20 px from it -> new cluster.
        let cfg = PostConfig {
            sun_cluster_radius: 20,
            ..PostConfig::like_cpu_reference()
        };
        let out = run(
            cfg,
            &[s(10, 10), s(29, 10), s(39, 10), m(300, 300), m(60, 10)],
        );
        assert_eq!(out.sun_points, vec![p(19, 10), p(39, 10)]);
        // (60,10) is 21 px from the sun point (39,10), and 21 < 25: removed.
        assert_eq!(out.markers, vec![p(300, 300)]);
        assert_eq!(out.stats.sun_filtered, 1);
    }

    #[test]
    fn grid_path_of_the_sun_filter_equals_brute_force() {
        // 200 markers x 300 sun words is far above the grid threshold.
        let mut seed = 12345u32;
        let mut next = |n: u32| {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            u16::try_from((seed >> 8) % n).unwrap()
        };
        let markers: Vec<Point> = (0..200).map(|_| p(next(752), next(480))).collect();
        let sun: Vec<Point> = (0..300).map(|_| p(next(300), next(200))).collect();
        let mut words: Vec<u32> = markers.iter().map(|q| m(q.x, q.y)).collect();
        words.extend(sun.iter().map(|q| s(q.x, q.y)));
        let cfg = PostConfig {
            merge_distance: 0,
            max_markers: usize::MAX,
            max_clusters: usize::MAX,
            ..PostConfig::default()
        };
        let out = run(cfg, &words);
        let want: Vec<Point> = markers
            .into_iter()
            .filter(|q| !sun.iter().any(|&z| q.closer_than(z, 8)))
            .collect();
        assert!(
            out.stats.sun_filtered > 10,
            "the scene must exercise the filter"
        );
        assert_eq!(out.markers, want);
    }

    #[test]
    fn bad_image_size_is_an_error() {
        let cfg = PostConfig {
            width: 0,
            ..PostConfig::default()
        };
        assert_eq!(
            PostProcessor::new(cfg).unwrap_err(),
            PostprocessError::BadImageSize {
                width: 0,
                height: 480
            }
        );
        let cfg = PostConfig {
            height: 0x8000,
            ..PostConfig::default()
        };
        assert!(PostProcessor::new(cfg).is_err());
    }

    #[test]
    fn buffers_are_reused_without_leaking_state() {
        let mut pp = PostProcessor::new(PostConfig::default()).unwrap();
        let mut out = PostOutput::default();
        pp.process_into(&[m(100, 100), s(300, 300), 0], &mut out);
        pp.process_into(&[m(200, 200), 0], &mut out);
        assert_eq!(out.markers, vec![p(200, 200)]);
        assert!(out.sun_points.is_empty());
        assert_eq!(out.stats.marker_words, 1);
    }
}
