// SPDX-License-Identifier: MIT OR Apache-2.0
//! The daemon's word path reproduces the software detector on every shared FAST vector: the
//! detector's raw peaks and sun points, encoded as FPGA detection words and run through
//! `fpga_regs::postprocess` with the reference's filter (no merging, 25 px sun distance), give
//! exactly the vector's published points.
//!
//! This pins the word format and the post-processing filter against the reference; the twin's
//! own FAST pipeline (which emits the words itself) is checked in crates/fpga-twin.

#[cfg(test)]
mod tests {

    use fast_detect::{Detector, DetectorConfig};
    use fpga_regs::detection::Detection;
    use fpga_regs::postprocess::{PostConfig, PostProcessor};

    #[test]
    fn words_plus_postprocess_equal_the_detector_on_every_vector() {
        let dirs = test_vectors::fast_frames();
        let cfg = PostConfig {
            merge_distance: 0,
            sun_distance: 25,
            sun_cluster_radius: 0,
            max_markers: usize::MAX,
            max_sun_points: usize::MAX,
            max_clusters: usize::MAX,
            ..PostConfig::default()
        };
        let mut pp = PostProcessor::new(cfg).unwrap();
        let mut filtered = 0;
        for dir in dirs {
            let text = std::fs::read_to_string(dir.join("config.json")).unwrap();
            let json: serde_json::Value = serde_json::from_str(&text).unwrap();
            let t = json
                .get("threshold")
                .and_then(|v| v.as_u64())
                .unwrap_or(200);
            let mask = json
                .get("mask")
                .and_then(|m| m.as_str())
                .map(|m| image::open(dir.join(m)).unwrap().into_luma8().into_raw());
            let img = image::open(dir.join("image.png")).unwrap().into_luma8();
            let cfg = DetectorConfig::from_threshold(u8::try_from(t).unwrap());
            let d = Detector::new(cfg, 752, 480)
                .unwrap()
                .detect(img.as_raw(), mask.as_deref())
                .unwrap();
            let words: Vec<u32> = d
                .raw_markers
                .iter()
                .map(|p| Detection::marker(p.x, p.y))
                .chain(d.sun_points.iter().map(|p| Detection::sun(p.x, p.y)))
                .map(|w| w.encode().unwrap())
                .chain([0])
                .collect();
            let out = pp.process(&words);
            let pts = |v: &[fpga_regs::postprocess::Point]| {
                v.iter().map(|p| (p.x, p.y)).collect::<Vec<_>>()
            };
            let want: Vec<(u16, u16)> = d.points.iter().map(|p| (p.x, p.y)).collect();
            let want_sun: Vec<(u16, u16)> = d.sun_points.iter().map(|p| (p.x, p.y)).collect();
            assert_eq!(pts(&out.markers), want, "{}", dir.display());
            assert_eq!(pts(&out.sun_points), want_sun, "{}", dir.display());
            filtered += out.stats.sun_filtered;
        }
        // Some vectors (f03, f11) have markers near the sun: the filter must have worked.
        assert!(filtered > 0);
    }
}
