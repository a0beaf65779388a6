// SPDX-License-Identifier: MIT OR Apache-2.0
//! The u-dma-buf sync path against the twin: the daemon maps `DEVROOT/mem` cached, its ioctls
//! answer ENOTTY there, and the sync values of real frame and detection traffic land in the
//! twin's attribute files, encoding ring ranges of the layout.
#![allow(clippy::tests_outside_test_module)]

mod common;

use uvdar_hps::config::Config;
use uvdar_hps::hw::Layout;

const FRAME_BYTES: usize = fpga_regs::map::FRAME_BYTES;

/// (offset, size field, direction) of an inline sync value read back from a file.
fn decode(path: &std::path::Path) -> (usize, usize, u64) {
    let text = std::fs::read_to_string(path).unwrap();
    let hex = text
        .trim()
        .strip_prefix("0x")
        .unwrap_or_else(|| panic!("{} holds {text:?}, not a hex sync value", path.display()));
    let v = u64::from_str_radix(hex, 16).unwrap();
    assert_eq!(v & 1, 1, "valid bit missing in {v:#x}");
    ((v >> 32) as usize, (v & 0xFFFF_FFF0) as usize, (v >> 2) & 3)
}

/// Whether `(off, size)` is a frame slot or (part of) a detection slot of `layout`.
fn is_ring_range(layout: &Layout, off: usize, size: usize) -> bool {
    let frame = (0..layout.slots()).any(|i| layout.slot_offset(i) == off && size == FRAME_BYTES);
    let det_bytes = usize::from(Layout::DET_SLOT_WORDS) * 4;
    let det = (0..usize::from(Layout::DET_SLOTS))
        .any(|i| layout.det_offset() + i * det_bytes == off && size <= det_bytes);
    frame || det
}

#[test]
fn frame_and_detection_traffic_syncs_through_the_twins_attribute_files() {
    let config = Config::default();
    let layout = Layout::new(config.pipeline.ring_slots);
    let mut h = common::Harness::start(config);
    let attrs = h.twin.devroot.join("udmabuf0");
    let frames = h.run_frames(6);
    assert_eq!(frames.len(), 6);
    let status = h.status();
    assert!(status["frames"].as_u64().unwrap_or(0) >= 6, "{status}");
    // The daemon stops first (the twin and its devroot stay): a sync write in progress
    // (truncate, then write) must not be read half-done.
    h.stop.stop();
    h.thread.take().unwrap().join().unwrap().unwrap();
    for name in ["sync_for_device", "sync_for_cpu"] {
        let (off, size, dir) = decode(&attrs.join(name));
        assert_eq!(dir, 2, "{name}: direction FROM_DEVICE");
        assert!(
            is_ring_range(&layout, off, size),
            "{name}: {off:#x}+{size:#x} is not a ring range"
        );
    }
}
