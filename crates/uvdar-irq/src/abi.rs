// SPDX-License-Identifier: MIT OR Apache-2.0
//! The records of `kmod/include/uapi/uvdar_irq.h`, byte for byte.
//!
//! The structs are `#[repr(C)]` mirrors used as ioctl arguments; the const assertions below
//! pin their sizes and field offsets to the C header's, on every target (the header uses only
//! fixed-width types, explicit padding and an aligned 64-bit timestamp, so 32-bit ARM and
//! x86-64 agree). Records travelling as bytes (read(), the twin's socket) are decoded with
//! `from_bytes` and encoded with `to_bytes` in native byte order, which is what the kernel
//! writes and what the twin, running on the same host, sends.

use core::mem::{align_of, offset_of, size_of};

/// Maximum number of lines one device has (`UVDAR_IRQ_MAX_LINES`).
pub const MAX_LINES: usize = 32;
/// Maximum number of register windows one device has (`UVDAR_IRQ_MAX_WINDOWS`).
pub const MAX_WINDOWS: usize = 4;
/// Size of a line or window name including its NUL (`UVDAR_IRQ_NAME_LEN`).
pub const NAME_LEN: usize = 16;

/// Event flag: records for this reader were dropped before this one (`UVDAR_IRQ_EVENT_OVERFLOW`).
pub const EVENT_OVERFLOW: u32 = 1 << 0;
/// Event flag: the level line is masked until re-armed (`UVDAR_IRQ_EVENT_MASKED`).
pub const EVENT_MASKED: u32 = 1 << 1;

/// Line trigger type: edge (`UVDAR_IRQ_TRIGGER_EDGE`).
pub const TRIGGER_EDGE: u32 = 0;
/// Line trigger type: level (`UVDAR_IRQ_TRIGGER_LEVEL`).
pub const TRIGGER_LEVEL: u32 = 1;

/// Magic number of the ioctls (`UVDAR_IRQ_IOC_MAGIC`).
pub const IOC_MAGIC: u8 = 0xB7;

/// `struct uvdar_irq_event`: one interrupt as read() returns it.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RawEvent {
    /// Line index (position in the node's interrupt-names).
    pub line: u32,
    /// `EVENT_*` flags.
    pub flags: u32,
    /// Per-line sequence number, 1 for the first interrupt after probe.
    pub seqno: u32,
    /// Reserved, 0.
    pub padding: u32,
    /// CLOCK_MONOTONIC nanoseconds taken in the hard interrupt handler.
    pub timestamp_ns: u64,
}

/// `struct uvdar_irq_line_info`: one line of the line table.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RawLineInfo {
    /// Line index.
    pub line: u32,
    /// `TRIGGER_*`.
    pub trigger: u32,
    /// 1 if enabled.
    pub enabled: u32,
    /// 1 if a level line fired and waits to be re-armed.
    pub masked: u32,
    /// NUL-terminated name.
    pub name: [u8; NAME_LEN],
}

/// `struct uvdar_irq_device_info`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RawDeviceInfo {
    /// Number of lines.
    pub num_lines: u32,
    /// Number of register windows.
    pub num_windows: u32,
    /// Capacity of this opener's queue in records.
    pub queue_len: u32,
    /// Reserved, 0.
    pub padding: u32,
}

/// `struct uvdar_irq_counters`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RawCounters {
    /// Line index (in).
    pub line: u32,
    /// Reserved, 0.
    pub padding: u32,
    /// Interrupts handled since probe.
    pub interrupts: u64,
    /// Times the level line was masked.
    pub masks: u64,
    /// Records of this line this opener lost to a full queue.
    pub dropped: u64,
}

/// `struct uvdar_irq_window_info`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RawWindowInfo {
    /// Window index (in).
    pub index: u32,
    /// Reserved, 0.
    pub padding: u32,
    /// Physical base address.
    pub phys: u64,
    /// Size in bytes.
    pub size: u64,
    /// Offset to pass to mmap() (equal to `phys`).
    pub mmap_offset: u64,
    /// NUL-terminated name.
    pub name: [u8; NAME_LEN],
}

// Layout of the C header (x86-64 and 32-bit ARM EABI alike); the integration test
// `abi_matches_header` also compiles the header and compares these numbers.
const _: () = {
    assert!(size_of::<RawEvent>() == 24 && align_of::<RawEvent>() == 8);
    assert!(offset_of!(RawEvent, line) == 0 && offset_of!(RawEvent, flags) == 4);
    assert!(offset_of!(RawEvent, seqno) == 8 && offset_of!(RawEvent, padding) == 12);
    assert!(offset_of!(RawEvent, timestamp_ns) == 16);
    assert!(size_of::<RawLineInfo>() == 32);
    assert!(offset_of!(RawLineInfo, trigger) == 4 && offset_of!(RawLineInfo, enabled) == 8);
    assert!(offset_of!(RawLineInfo, masked) == 12 && offset_of!(RawLineInfo, name) == 16);
    assert!(size_of::<RawDeviceInfo>() == 16);
    assert!(size_of::<RawWindowInfo>() == WINDOW_INFO_SIZE);
    assert!(offset_of!(RawWindowInfo, mmap_offset) == 24 && offset_of!(RawWindowInfo, name) == 32);
    assert!(size_of::<RawCounters>() == 32 && offset_of!(RawCounters, interrupts) == 8);
    assert!(offset_of!(RawCounters, masks) == 16 && offset_of!(RawCounters, dropped) == 24);
    assert!(size_of::<RawWindowInfo>() == 48 && offset_of!(RawWindowInfo, phys) == 8);
    assert!(offset_of!(RawWindowInfo, size) == 16 && offset_of!(RawWindowInfo, mmap_offset) == 24);
    assert!(offset_of!(RawWindowInfo, name) == 32);
};

/// Size in bytes of one event record.
pub const EVENT_SIZE: usize = size_of::<RawEvent>();
/// Size in bytes of one line-table entry.
pub const LINE_INFO_SIZE: usize = size_of::<RawLineInfo>();

fn u32_at(b: &[u8], at: usize) -> u32 {
    let mut w = [0u8; 4];
    w.copy_from_slice(&b[at..at + 4]);
    u32::from_ne_bytes(w)
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    let mut w = [0u8; 8];
    w.copy_from_slice(&b[at..at + 8]);
    u64::from_ne_bytes(w)
}

impl RawEvent {
    /// Decode one record.
    pub fn from_bytes(b: &[u8; EVENT_SIZE]) -> Self {
        Self {
            line: u32_at(b, 0),
            flags: u32_at(b, 4),
            seqno: u32_at(b, 8),
            padding: u32_at(b, 12),
            timestamp_ns: u64_at(b, 16),
        }
    }

    /// Encode one record (what the twin sends).
    pub fn to_bytes(&self) -> [u8; EVENT_SIZE] {
        let mut b = [0u8; EVENT_SIZE];
        b[0..4].copy_from_slice(&self.line.to_ne_bytes());
        b[4..8].copy_from_slice(&self.flags.to_ne_bytes());
        b[8..12].copy_from_slice(&self.seqno.to_ne_bytes());
        b[12..16].copy_from_slice(&self.padding.to_ne_bytes());
        b[16..24].copy_from_slice(&self.timestamp_ns.to_ne_bytes());
        b
    }
}

impl RawLineInfo {
    /// Decode one line-table entry.
    pub fn from_bytes(b: &[u8; LINE_INFO_SIZE]) -> Self {
        let mut name = [0u8; NAME_LEN];
        name.copy_from_slice(&b[16..32]);
        Self {
            line: u32_at(b, 0),
            trigger: u32_at(b, 4),
            enabled: u32_at(b, 8),
            masked: u32_at(b, 12),
            name,
        }
    }

    /// Encode one line-table entry (what the twin sends on connect).
    pub fn to_bytes(&self) -> [u8; LINE_INFO_SIZE] {
        let mut b = [0u8; LINE_INFO_SIZE];
        b[0..4].copy_from_slice(&self.line.to_ne_bytes());
        b[4..8].copy_from_slice(&self.trigger.to_ne_bytes());
        b[8..12].copy_from_slice(&self.enabled.to_ne_bytes());
        b[12..16].copy_from_slice(&self.masked.to_ne_bytes());
        b[16..32].copy_from_slice(&self.name);
        b
    }
}

/// Size of `struct uvdar_irq_window_info` (one entry of the twin's window table).
pub const WINDOW_INFO_SIZE: usize = 48;

/// Size of a control packet a reader sends to the twin's socket ([`RawControl`]).
pub const CONTROL_SIZE: usize = 8;

/// [`RawControl::op`]: enable (re-arm) line `line`, the socket's `UVDAR_IRQ_IOC_ENABLE`.
pub const CONTROL_ENABLE: u32 = 1;

impl RawWindowInfo {
    /// Decode one window-table entry.
    pub fn from_bytes(b: &[u8; WINDOW_INFO_SIZE]) -> Self {
        let u64_at = |o: usize| {
            let mut w = [0u8; 8];
            w.copy_from_slice(&b[o..o + 8]);
            u64::from_ne_bytes(w)
        };
        let mut name = [0u8; NAME_LEN];
        name.copy_from_slice(&b[32..48]);
        Self {
            index: u32_at(b, 0),
            padding: u32_at(b, 4),
            phys: u64_at(8),
            size: u64_at(16),
            mmap_offset: u64_at(24),
            name,
        }
    }

    /// Encode one window-table entry (what the twin sends after the line table).
    pub fn to_bytes(&self) -> [u8; WINDOW_INFO_SIZE] {
        let mut b = [0u8; WINDOW_INFO_SIZE];
        b[0..4].copy_from_slice(&self.index.to_ne_bytes());
        b[4..8].copy_from_slice(&self.padding.to_ne_bytes());
        b[8..16].copy_from_slice(&self.phys.to_ne_bytes());
        b[16..24].copy_from_slice(&self.size.to_ne_bytes());
        b[24..32].copy_from_slice(&self.mmap_offset.to_ne_bytes());
        b[32..48].copy_from_slice(&self.name);
        b
    }
}

/// A request from a reader of the twin's socket to the twin (the socket's ioctls): two
/// native-endian `u32`, the operation ([`CONTROL_ENABLE`]) and the line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RawControl {
    /// Operation.
    pub op: u32,
    /// Line index.
    pub line: u32,
}

impl RawControl {
    /// Encode.
    pub fn to_bytes(&self) -> [u8; CONTROL_SIZE] {
        let mut b = [0u8; CONTROL_SIZE];
        b[0..4].copy_from_slice(&self.op.to_ne_bytes());
        b[4..8].copy_from_slice(&self.line.to_ne_bytes());
        b
    }

    /// Decode.
    pub fn from_bytes(b: &[u8; CONTROL_SIZE]) -> Self {
        let mut w = [0u8; 4];
        w.copy_from_slice(&b[0..4]);
        let op = u32::from_ne_bytes(w);
        w.copy_from_slice(&b[4..8]);
        Self {
            op,
            line: u32::from_ne_bytes(w),
        }
    }
}

/// Encode `name` as a NUL-terminated name field; `None` if it does not fit (15 bytes at most).
pub fn encode_name(name: &str) -> Option<[u8; NAME_LEN]> {
    let bytes = name.as_bytes();
    if bytes.len() >= NAME_LEN || bytes.contains(&0) {
        return None;
    }
    let mut out = [0u8; NAME_LEN];
    out[..bytes.len()].copy_from_slice(bytes);
    Some(out)
}

/// Decode a NUL-terminated name field; `None` without a NUL or with invalid UTF-8.
pub fn decode_name(field: &[u8; NAME_LEN]) -> Option<&str> {
    let end = field.iter().position(|&c| c == 0)?;
    core::str::from_utf8(&field[..end]).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn event_round_trips_through_bytes() {
        let ev = RawEvent {
            line: 3,
            flags: EVENT_OVERFLOW | EVENT_MASKED,
            seqno: 0xDEAD_BEEF,
            padding: 0,
            timestamp_ns: 0x0123_4567_89AB_CDEF,
        };
        let bytes = ev.to_bytes();
        assert_eq!(&bytes[8..12], &0xDEAD_BEEFu32.to_ne_bytes());
        assert_eq!(&bytes[16..24], &0x0123_4567_89AB_CDEFu64.to_ne_bytes());
        assert_eq!(RawEvent::from_bytes(&bytes), ev);
    }

    #[test]
    fn line_info_round_trips_and_names_decode() {
        let info = RawLineInfo {
            line: 2,
            trigger: TRIGGER_LEVEL,
            enabled: 1,
            masked: 0,
            name: encode_name("detections").unwrap(),
        };
        let back = RawLineInfo::from_bytes(&info.to_bytes());
        assert_eq!(back, info);
        assert_eq!(decode_name(&back.name), Some("detections"));
    }

    #[test]
    fn names_that_do_not_fit_are_refused() {
        assert!(encode_name("fifteen-chars-x").is_some());
        assert!(encode_name("sixteen-chars-xx").is_none());
        assert!(encode_name("nul\0inside").is_none());
        assert_eq!(decode_name(&[b'a'; NAME_LEN]), None);
        let mut bad = [0u8; NAME_LEN];
        bad[0] = 0xFF;
        assert_eq!(decode_name(&bad), None);
    }
}
