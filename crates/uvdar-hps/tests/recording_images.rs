// SPDX-License-Identifier: MIT OR Apache-2.0
//! `recording.image_every` is applied once (issue 17, item 7): the default keeps at least 95 %
//! of every second image.
#![cfg(feature = "twin")]

mod common;

#[cfg(test)]
mod tests {
    use serde_json::{json, Value};
    use uvdar_hps::config::Config;
    use uvdar_record::info::Info;
    use uvdar_record::read::Recording;

    use crate::common::Harness;

    /// Frames and images of a recording of `frames` twin frames at `every`.
    fn images_of(every: u32, frames: u32) -> (u64, u64) {
        let mut cfg = Config::default();
        cfg.recording.image_every = every;
        cfg.recording.min_free_mib = 0;
        cfg.pipeline.recorder_queue = 1000;
        let h = Harness::start(cfg);
        h.call("record.start", Value::Null).unwrap();
        h.run_frames(frames);
        let stopped = h.call("record.stop", json!({})).unwrap();
        let file = stopped["files"][0].as_str().unwrap().to_owned();
        let info = Info::of(&Recording::open(std::path::Path::new(&file)).unwrap()).unwrap();
        let images = info.channels.get("/camera/image").copied().unwrap_or(0);
        (info.frames, images)
    }

    #[test]
    fn image_every_thins_the_stored_images_once() {
        // Every image the daemon has: the reference.
        let (_, all) = images_of(1, 120);
        for every in [2u32, 3] {
            let (frames, images) = images_of(every, 120);
            let expected = all as f64 / f64::from(every);
            assert!(
                frames >= 114 && (images as f64 - expected).abs() <= expected * 0.15 + 2.0,
                "image_every = {every}: {images} images in {frames} frames; {all} at 1, so \
                 about {expected:.0} expected"
            );
        }
    }

    #[test]
    fn the_default_image_every_keeps_95_percent_of_every_second_image() {
        let (frames, images) = images_of(2, 120);
        let expected = frames / 2;
        assert!(
            images * 100 >= expected * 95,
            "{images} images in {frames} frames, expected {expected}"
        );
    }
}
