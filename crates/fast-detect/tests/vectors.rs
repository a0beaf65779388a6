// SPDX-License-Identifier: MIT OR Apache-2.0
//! The detector against every golden vector in `shared/vectors/fast/` (exact match of points,
//! sun points and the published flag, in order).
//!
//! Vectors are found at `$UVDAR_VECTORS/fast` or the repository's copy (`crates/test-vectors/data/fast`).

#[cfg(test)]
mod tests {
    use std::path::Path;

    use fast_detect::{Detector, DetectorConfig, Point};
    use serde_json::Value;

    fn grey(path: &Path) -> (Vec<u8>, usize, usize) {
        let img = image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let img = img.as_luma8().expect("vector images are 8-bit grey");
        (
            img.as_raw().clone(),
            img.width() as usize,
            img.height() as usize,
        )
    }

    fn config(dir: &Path) -> (DetectorConfig, Option<Vec<u8>>) {
        let v: Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("config.json")).unwrap())
                .unwrap();
        let get = |k: &str| {
            v.get(k)
                .and_then(Value::as_u64)
                .map(|x| u8::try_from(x).unwrap())
        };
        let mut cfg = DetectorConfig::from_threshold(get("threshold").unwrap_or(200));
        if let Some(d) = get("threshold_diff") {
            cfg.threshold_diff = d;
        }
        if let Some(s) = get("threshold_sun") {
            cfg.threshold_sun = s;
        }
        let mask = v
            .get("mask")
            .and_then(Value::as_str)
            .map(|m| grey(&dir.join(m)).0);
        (cfg, mask)
    }

    fn points(v: &Value) -> Vec<Point> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|p| Point {
                x: u16::try_from(p[0].as_u64().unwrap()).unwrap(),
                y: u16::try_from(p[1].as_u64().unwrap()).unwrap(),
            })
            .collect()
    }

    #[test]
    fn every_fast_vector_matches_exactly() {
        let dirs = test_vectors::fast_frames();
        let mut failures = Vec::new();
        for dir in &dirs {
            let (img, w, h) = grey(&dir.join("image.png"));
            let (cfg, mask) = config(dir);
            let expected: Value =
                serde_json::from_str(&std::fs::read_to_string(dir.join("expected.json")).unwrap())
                    .unwrap();
            let got = Detector::new(cfg, w, h)
                .unwrap()
                .detect(&img, mask.as_deref())
                .unwrap();
            let name = dir.file_name().unwrap().to_string_lossy().into_owned();
            if got.points != points(&expected["points"])
                || got.sun_points != points(&expected["sun_points"])
                || got.published != expected["published"].as_bool().unwrap()
            {
                failures.push(format!(
                    "{name}: got {} points / {} sun / published {}; expected {} / {} / {}",
                    got.points.len(),
                    got.sun_points.len(),
                    got.published,
                    expected["points"].as_array().unwrap().len(),
                    expected["sun_points"].as_array().unwrap().len(),
                    expected["published"]
                ));
            }
        }
        assert!(
            failures.is_empty(),
            "mismatching vectors:\n{}",
            failures.join("\n")
        );
    }
}
