// SPDX-License-Identifier: MIT OR Apache-2.0
//! The ROS 1 sink: every processed frame to the flight computer through `uvdar_ros`
//! (docs/ros.md). Frames wait in the sink's own bounded queue and are published from its thread,
//! so the pipeline never waits on the network; the node's status is `status --json`'s `ros`.

use std::sync::Arc;

use uvdar_ros::{blinker_value, RosPublisher};

use super::frame::{FrameDetections, ProcessedFrame};
use super::sink::{Delivery, QueuedSink, Sink};
use crate::config::{RosSection, RosSectionError};

/// Frames the ROS sink may hold before it drops (its thread only serialises and queues).
pub const ROS_QUEUE: usize = 16;

/// Why the ROS sink could not start.
#[derive(Debug, thiserror::Error)]
pub enum RosSinkError {
    /// The `[ros]` section is not acceptable.
    #[error("invalid [ros] settings")]
    Config(#[from] RosSectionError),
    /// The node could not start (listening address, threads).
    #[error("cannot start the ROS node")]
    Node(#[from] uvdar_ros::RosError),
    /// The sink's thread could not start.
    #[error("cannot start the ROS sink thread")]
    Thread(#[from] std::io::Error),
}

/// The `ros` sink.
#[derive(Debug)]
pub struct RosSink {
    node: Arc<RosPublisher>,
    queue: QueuedSink,
}

impl RosSink {
    /// Start the node for `section` (a `width`×`height` sensor; `sequences` is the number of
    /// blink sequences HT4D matches, for upstream's value rule).
    pub fn new(
        section: &RosSection,
        width: u32,
        height: u32,
        sequences: usize,
    ) -> Result<Self, RosSinkError> {
        let node = Arc::new(RosPublisher::spawn(section.to_ros_config(width, height)?)?);
        let n = node.clone();
        let queue = QueuedSink::spawn("ros", ROS_QUEUE, move |f| {
            publish(&n, &f, sequences);
            true
        })?;
        Ok(Self { node, queue })
    }
}

/// One frame's messages: markers and sun points always, blinkers and the frame rate when HT4D
/// computed, the image when the frame carries one.
fn publish(node: &RosPublisher, f: &ProcessedFrame, sequences: usize) {
    let d = &f.detections;
    let pts = |v: &[(i32, i32)]| -> Vec<(f64, f64)> {
        v.iter()
            .map(|&(x, y)| (f64::from(x), f64::from(y)))
            .collect()
    };
    node.offer_markers(d.wall_ns, &pts(&d.markers), &pts(&d.sun_points));
    if f.result.is_some() {
        let blinkers: Vec<(f64, f64, f64)> = f
            .blinkers()
            .iter()
            .map(|t| {
                (
                    f64::from(t.x),
                    f64::from(t.y),
                    blinker_value(t.id, sequences),
                )
            })
            .collect();
        // The pipeline's measured frame rate (frames over the last second).
        #[allow(clippy::cast_possible_truncation)]
        node.offer_blinkers(d.wall_ns, &blinkers, f.fps as f32);
    }
    if let Some(img) = &f.image {
        let (w, h) = node.image_size();
        node.offer_image(d.wall_ns, img.pixels(), w, h);
    }
}

impl Sink for RosSink {
    fn name(&self) -> &str {
        "ros"
    }

    fn wants_image(&mut self, _d: &FrameDetections) -> bool {
        self.node.image_due()
    }

    fn offer(&mut self, frame: &Arc<ProcessedFrame>) -> Delivery {
        self.queue.offer(frame)
    }

    fn detail(&mut self) -> Option<serde_json::Value> {
        serde_json::to_value(self.node.status()).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::super::frame::Ht4dResult;
    use super::*;
    use std::io::Read;
    use std::time::Duration;
    use uvdar_ros::msg::{uvdar_core, RosMessage};
    use uvdar_ros::tcpros::{read_header, write_header};

    fn track(x: i32, y: i32, id: Option<usize>) -> ht4d::Track {
        ht4d::Track {
            x,
            y,
            id,
            source: ht4d::Source::Visible,
            signal: ht4d::Signal::default(),
            yaw: None,
            pitch: None,
            all_culled: false,
            index: 0,
            peak_value: None,
        }
    }

    fn subscribe(sink: &RosSink, topic: &str) -> std::net::TcpStream {
        let mut s = std::net::TcpStream::connect(sink.node.tcpros_addr()).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        let md5 = uvdar_core::ImagePointsWithFloatStamped::MD5SUM;
        write_header(
            &mut s,
            &[("callerid", "/t"), ("topic", topic), ("md5sum", md5)],
        )
        .unwrap();
        assert!(!read_header(&mut s).unwrap().contains_key("error"));
        s
    }

    fn next(s: &mut std::net::TcpStream) -> Vec<u8> {
        let mut len = [0u8; 4];
        s.read_exact(&mut len).unwrap();
        let mut body = vec![0u8; u32::from_le_bytes(len) as usize];
        s.read_exact(&mut body).unwrap();
        body
    }

    #[test]
    fn frames_become_the_contract_messages() {
        // Nothing listens there: the node stays `connecting` and still serves subscribers.
        let section = RosSection {
            master_uri: "http://127.0.0.1:9/".into(),
            uav_name: "uav5".into(),
            ..RosSection::default()
        };
        let mut sink = RosSink::new(&section, 752, 480, 3).unwrap();
        let mut markers = subscribe(&sink, "/uvdar_fpga/detector_node/markers");
        let mut blinkers = subscribe(&sink, "/uav5/uvdar/blinkers_seen");
        let t0 = std::time::Instant::now();
        while sink
            .node
            .status()
            .topics
            .iter()
            .filter(|t| t.subscribers == 1)
            .count()
            < 2
        {
            assert!(t0.elapsed() < Duration::from_secs(5));
            std::thread::sleep(Duration::from_millis(10));
        }
        let frame = Arc::new(ProcessedFrame {
            detections: FrameDetections {
                frame: 7,
                wall_ns: 1_800_000_000_250_000_000,
                markers: vec![(10, 20), (30, 40)],
                sun_points: vec![(1, 2)],
                ..FrameDetections::default()
            },
            image: None,
            image_miss: None,
            result: Some(Ht4dResult {
                blinkers: vec![track(10, 20, Some(2)), track(30, 40, None)],
                ht4d_ms: 1.0,
            }),
            latency_ms: 2.0,
            fps: 60.0,
            status: None,
            truth: None,
        });
        assert_eq!(sink.offer(&frame), Delivery::Taken);
        let stamp = uvdar_ros::msg::RosTime {
            secs: 1_800_000_000,
            nsecs: 250_000_000,
        };
        let p = |x, y, value| uvdar_core::Point2DWithFloat { x, y, value };
        let want = |points| {
            uvdar_core::ImagePointsWithFloatStamped {
                stamp,
                image_height: 480,
                image_width: 752,
                points,
            }
            .to_frame()[4..]
                .to_vec()
        };
        assert_eq!(
            next(&mut markers),
            want(vec![p(10.0, 20.0, 1.0), p(30.0, 40.0, 1.0)])
        );
        // Upstream's value rule: the id, −2 when unmatched.
        assert_eq!(
            next(&mut blinkers),
            want(vec![p(10.0, 20.0, 2.0), p(30.0, 40.0, -2.0)])
        );
        let detail = sink.detail().unwrap();
        assert_eq!(detail["state"], "connecting");
        assert_eq!(sink.name(), "ros");
        assert!(
            !sink.wants_image(&FrameDetections::default()),
            "image topic off"
        );
    }
}
