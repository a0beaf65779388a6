// SPDX-License-Identifier: MIT OR Apache-2.0
//! The streaming detector's words, post-processed by the daemon's code
//! (`fpga_regs::postprocess` with `PostConfig::like_cpu_reference`), against every shared FAST
//! vector (`crates/test-vectors/data/fast/`).

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use fpga_regs::postprocess::{PostConfig, PostOutput, PostProcessor};
    use fpga_twin::detector::{StreamingDetector, Thresholds};
    use fpga_twin::Frame;
    use serde_json::Value;

    fn vectors() -> PathBuf {
        test_vectors::dir("fast")
    }

    fn thresholds(cfg: &Value) -> Thresholds {
        // fast-reference §1 and vectors/README: defaults 200 / threshold div 2 / 150, stored as u8.
        let get = |k: &str| cfg.get(k).and_then(Value::as_u64);
        let marker = get("threshold").unwrap_or(200);
        let diff = get("threshold_diff").unwrap_or(marker / 2);
        let sun = get("threshold_sun").unwrap_or(150);
        let u8_of = |v: u64| u8::try_from(v % 256).unwrap();
        Thresholds {
            marker: u8_of(marker),
            diff: u8_of(diff),
            sun: u8_of(sun),
        }
    }

    fn points(v: &Value) -> Vec<(u16, u16)> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|p| {
                let c = |i: usize| u16::try_from(p[i].as_u64().unwrap()).unwrap();
                (c(0), c(1))
            })
            .collect()
    }

    fn pairs(out: &[fpga_regs::postprocess::Point]) -> Vec<(u16, u16)> {
        out.iter().map(|p| (p.x, p.y)).collect()
    }

    struct Case {
        name: String,
        dir: PathBuf,
        config: Value,
        expected: Value,
        out: PostOutput,
        words: Vec<u32>,
    }

    fn run_all() -> Vec<Case> {
        let mut det = StreamingDetector::new();
        let mut post = PostProcessor::new(PostConfig::like_cpu_reference()).unwrap();
        let mut dirs: Vec<PathBuf> = std::fs::read_dir(vectors())
            .expect("FAST vectors in crates/test-vectors/data/fast")
            .map(|e| e.unwrap().path())
            .collect();
        dirs.sort();
        dirs.into_iter()
            .map(|dir| {
                let read = |f: &str| -> Value {
                    serde_json::from_str(&std::fs::read_to_string(dir.join(f)).unwrap()).unwrap()
                };
                let (config, expected) = (read("config.json"), read("expected.json"));
                let frame = Frame::load_png(&dir.join("image.png")).unwrap();
                let mut words = Vec::new();
                det.process(&frame, thresholds(&config), &mut words);
                words.push(0);
                let out = post.process(&words);
                let name = dir.file_name().unwrap().to_string_lossy().into_owned();
                Case {
                    name,
                    dir,
                    config,
                    expected,
                    out,
                    words,
                }
            })
            .collect()
    }

    #[test]
    fn every_vector_without_a_mask_matches_exactly() {
        let cases = run_all();
        assert_eq!(cases.len(), 13, "the shared set has 13 frames");
        let mut checked = 0;
        for c in cases.iter().filter(|c| c.config.get("mask").is_none()) {
            assert_eq!(
                pairs(&c.out.sun_points),
                points(&c.expected["sun_points"]),
                "{}",
                c.name
            );
            assert_eq!(
                pairs(&c.out.markers),
                points(&c.expected["points"]),
                "{}",
                c.name
            );
            // detector.cpp publishes a frame only with at most 100 markers.
            let published = c.out.markers.len() <= 100;
            assert_eq!(
                Some(published),
                c.expected["published"].as_bool(),
                "{}",
                c.name
            );
            assert_eq!(c.out.stats.malformed, 0);
            checked += 1;
        }
        assert_eq!(checked, 12);
    }

    /// The FPGA design has no centre-mask memory, so f08_mask (the reference run with
    /// `use_masks`) cannot be reproduced by the words alone: LEDs inside the masked areas are
    /// reported. Pinned: the twin reports a superset, and dropping the markers whose peak lies
    /// in a masked pixel gives the reference list for this frame (in general a masked centre's
    /// marks could also hide a neighbour, which this filter cannot restore; docs/twin.md).
    #[test]
    fn mask_vector_difference_is_pinned() {
        let cases = run_all();
        let c = cases
            .iter()
            .find(|c| c.config.get("mask").is_some())
            .unwrap();
        let expected = points(&c.expected["points"]);
        let got = pairs(&c.out.markers);
        assert_eq!((got.len(), expected.len()), (20, 13), "{}", c.name);
        let mask_file = c.config["mask"].as_str().unwrap();
        let mask = image::open(c.dir.join(mask_file)).unwrap().into_luma8();
        let kept: Vec<(u16, u16)> = got
            .iter()
            .copied()
            .filter(|&(x, y)| mask.get_pixel(u32::from(x), u32::from(y))[0] != 0)
            .collect();
        assert_eq!(kept, expected);
        assert!(c.words.len() > got.len());
    }

    /// The daemon's default post-processing (merge 5 px, 8 px sun filter on raw sun words, at
    /// most 30 markers) is meant for a design reporting every passing pixel; on the twin's peak
    /// words it departs from the reference where pairs are close (f06) or markers sit 8–25 px
    /// from a sun (f03). Pinned so a change of either side is noticed (docs/twin.md).
    #[test]
    fn default_post_config_differs_where_documented() {
        let mut det = StreamingDetector::new();
        let mut post = PostProcessor::new(PostConfig::default()).unwrap();
        for (name, fewer) in [("f06_clusters", true), ("f03_near_sun", false)] {
            let dir = vectors().join(name);
            let read = |f: &str| -> Value {
                serde_json::from_str(&std::fs::read_to_string(dir.join(f)).unwrap()).unwrap()
            };
            let frame = Frame::load_png(&dir.join("image.png")).unwrap();
            let mut words = Vec::new();
            det.process(&frame, thresholds(&read("config.json")), &mut words);
            words.push(0);
            let got = post.process(&words).markers.len();
            let want = points(&read("expected.json")["points"]).len();
            if fewer {
                assert!(
                    got < want,
                    "{name}: merging should drop markers ({got} vs {want})"
                );
            } else {
                assert!(
                    got > want,
                    "{name}: the 8 px filter should keep more ({got} vs {want})"
                );
            }
        }
    }
}
