// SPDX-License-Identifier: MIT OR Apache-2.0
//! ROS 1 output of the UVDAR daemon: a drop-in for uvdar_core's blink processor.
//!
//! A [`RosPublisher`] is a ROS 1 node (XML-RPC slave API + TCPROS publishers, written here
//! against the ROS 1 wiki specs; see docs/ros.md for why) that registers with the flight
//! computer's master and publishes, per the contract of issue 15:
//! - blinkers (`uvdar_core/ImagePointsWithFloatStamped`) and the frame-rate estimate
//!   (`std_msgs/Float32`), one each per HT4D result ([`RosPublisher::offer_blinkers`]);
//! - markers and sun points (`uvdar_core/ImagePointsWithFloatStamped`, value 1.0), one each per
//!   frame ([`RosPublisher::offer_markers`]);
//! - optionally, throttled camera images (`sensor_msgs/Image` mono8, [`RosPublisher::offer_image`]).
//!
//! The input is plain data: pixel coordinates, wall-clock stamps in UNIX nanoseconds. The offer
//! functions never wait on the network; [`RosPublisher::status`] is what `status --json` shows
//! as `ros`.
//!
//! ```no_run
//! use uvdar_ros::{blinker_value, RosConfig, RosPublisher};
//! let cfg = RosConfig::new("http://192.168.12.1:11311/", "uav1", 752, 480);
//! let ros = RosPublisher::spawn(cfg)?;
//! let stamp_ns = 1_700_000_000_000_000_000;
//! ros.offer_markers(stamp_ns, &[(100.0, 200.0)], &[]);
//! // One HT4D result: (x, y, id) of each blinker, 3 sequences.
//! let blinkers = [(100.0, 200.0, blinker_value(Some(1), 3))];
//! ros.offer_blinkers(stamp_ns, &blinkers, 60.0);
//! println!("{}", ros.status().topics.len());
//! ros.shutdown();
//! # Ok::<(), uvdar_ros::RosError>(())
//! ```

// The board is 32-bit: every narrowing or sign-changing cast is checked (issue 14); the few
// that remain say why they cannot lose bits. Test code is exempt.
#![cfg_attr(
    not(test),
    warn(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_possible_wrap
    )
)]

pub mod config;
pub mod msg;
mod node;
pub mod tcpros;
pub mod xmlrpc;

pub use config::{ConfigError, RosConfig, RosTopics};
pub use node::{
    RosError, RosPublisher, RosState, RosStatus, TopicStatus, MASTER_PERIOD, MAX_CONNECTIONS,
    QUEUE_BYTES, QUEUE_MESSAGES, SHUTDOWN_BUDGET,
};

/// A blinker's `value` in `blinkers_seen` (uvdar_core's rule): its id when
/// `0 <= id <= sequences` (the number of sequences HT4D was given), otherwise -2 (not
/// identified, or an id outside the sequence set).
pub fn blinker_value(id: Option<usize>, sequences: usize) -> f64 {
    match id {
        // Ids are small (a few sequences); the conversion is exact.
        #[allow(clippy::cast_precision_loss)]
        Some(i) if i <= sequences => i as f64,
        _ => -2.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blinker_value_follows_upstream() {
        assert_eq!(blinker_value(Some(0), 4), 0.0);
        assert_eq!(blinker_value(Some(3), 4), 3.0);
        // Upstream's bound is inclusive: id == number of sequences keeps its id.
        assert_eq!(blinker_value(Some(4), 4), 4.0);
        assert_eq!(blinker_value(Some(5), 4), -2.0);
        assert_eq!(blinker_value(None, 4), -2.0);
        assert_eq!(blinker_value(Some(0), 0), 0.0);
    }
}
