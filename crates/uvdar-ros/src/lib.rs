// SPDX-License-Identifier: MIT OR Apache-2.0
//! ROS 1 output of the UVDAR daemon: a drop-in for uvdar_core's blink processor.
pub mod msg;
