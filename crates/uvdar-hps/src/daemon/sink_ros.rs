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
