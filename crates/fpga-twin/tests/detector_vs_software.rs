// SPDX-License-Identifier: MIT OR Apache-2.0
//! Beyond the shared vectors: on synthetic twin frames (dense LEDs, touching blobs, suns,
//! reflections, noise) and several threshold sets, the streaming detector's words after the
//! daemon's post-processing equal the software detector (`fast_detect`) marker for marker.

mod common;

#[cfg(test)]
mod tests {
    use fast_detect::{Detector, DetectorConfig};
    use fpga_regs::postprocess::{PostConfig, PostProcessor};
    use fpga_twin::detector::{StreamingDetector, Thresholds};
    use fpga_twin::frame::{HEIGHT, WIDTH};
    use fpga_twin::{Scene, SceneConfig, SunSpec};

    use crate::common::tbs_l14;

    fn scenes() -> Vec<Scene> {
        let mut out = Vec::new();
        // Dense: 5 drones × 4 LEDs close together, so blobs touch and marks interact.
        let mut dense = SceneConfig::new(77, tbs_l14());
        dense.drones = 5;
        dense.leds_per_drone = 4;
        dense.led_radius = (3.0, 7.0);
        dense.led_sigma = (0.8, 2.6);
        dense.max_speed = 3.0;
        out.push(dense);
        // A drifting sun with LEDs and reflections, noisy.
        let mut sunny = SceneConfig::new(78, tbs_l14());
        sunny.sun = Some(SunSpec {
            x: 380.0,
            y: 230.0,
            radius: 35.0,
            edge: 6.0,
            drift: (1.5, 0.5),
        });
        sunny.noise_sigma = 5.0;
        sunny.static_reflections = 6;
        sunny.flickering_reflections = 6;
        out.push(sunny);
        // A small sun at the border, dim LEDs.
        let mut edge = SceneConfig::new(79, tbs_l14());
        edge.sun = Some(SunSpec {
            x: 5.0,
            y: 470.0,
            radius: 18.0,
            edge: 4.0,
            drift: (0.0, -0.5),
        });
        edge.led_amp = (120.0, 200.0);
        out.push(edge);
        out.into_iter().map(|c| Scene::new(c).unwrap()).collect()
    }

    #[test]
    fn streaming_words_equal_the_software_detector_on_twin_frames() {
        let sets = [
            Thresholds {
                marker: 120,
                diff: 60,
                sun: 240,
            },
            Thresholds {
                marker: 200,
                diff: 100,
                sun: 150,
            },
            Thresholds {
                marker: 50,
                diff: 25,
                sun: 150,
            },
        ];
        let mut stream = StreamingDetector::new();
        let mut post = PostProcessor::new(PostConfig::like_cpu_reference()).unwrap();
        let mut compared = 0;
        let mut markers = 0;
        let mut suns = 0;
        for scene in scenes() {
            for k in (0..60).step_by(6) {
                let (frame, _) = scene.render(k);
                for th in sets {
                    let cfg = DetectorConfig {
                        threshold: th.marker,
                        threshold_diff: th.diff,
                        threshold_sun: th.sun,
                        max_markers: 100,
                    };
                    let mut soft = Detector::new(cfg, WIDTH, HEIGHT).unwrap();
                    let want = soft.detect(frame.pixels(), None).unwrap();
                    let mut words = Vec::new();
                    stream.process(&frame, th, &mut words);
                    words.push(0);
                    let got = post.process(&words);
                    let pairs =
                        |v: &[fast_detect::Point]| v.iter().map(|p| (p.x, p.y)).collect::<Vec<_>>();
                    let mine = |v: &[fpga_regs::postprocess::Point]| {
                        v.iter().map(|p| (p.x, p.y)).collect::<Vec<_>>()
                    };
                    assert_eq!(
                        mine(&got.sun_points),
                        pairs(&want.sun_points),
                        "frame {k} {th:?}"
                    );
                    assert_eq!(mine(&got.markers), pairs(&want.points), "frame {k} {th:?}");
                    markers += got.markers.len();
                    suns += got.sun_points.len();
                    compared += 1;
                }
            }
        }
        assert_eq!(compared, 90);
        // The comparison must have exercised both kinds of output.
        assert!(
            markers > 500 && suns > 10,
            "{markers} markers, {suns} sun points"
        );
    }
}
