// SPDX-License-Identifier: MIT OR Apache-2.0
//! Typed views of the ABI records.

use crate::abi::{self, RawEvent, RawLineInfo, RawWindowInfo};
use crate::error::IrqError;

/// How a line is triggered, from its device-tree interrupt specifier.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Trigger {
    /// Edge: every edge is one record; the line stays armed.
    Edge,
    /// Level: the kernel masks the line after each record until [`crate::IrqDevice::enable`].
    Level,
}

/// One interrupt line of the device.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Line {
    /// Line number (position in interrupt-names); [`Event::line`] refers to it.
    pub index: u32,
    /// Name from interrupt-names ("frame", "detections", "replay", "dma0".."dma7").
    pub name: String,
    /// Trigger type.
    pub trigger: Trigger,
    /// Enabled (not disabled by an opener).
    pub enabled: bool,
    /// A level line that fired and waits to be re-armed.
    pub masked: bool,
}

impl Line {
    /// Check and convert one line-table entry, expected to describe line `index`.
    pub(crate) fn from_raw(raw: &RawLineInfo, index: u32) -> Result<Self, IrqError> {
        let bad = |reason: String| IrqError::BadLineTable { reason };
        if raw.line != index {
            return Err(bad(format!("entry {index} describes line {}", raw.line)));
        }
        let name = abi::decode_name(&raw.name)
            .ok_or_else(|| bad(format!("line {index} has no NUL-terminated UTF-8 name")))?;
        let trigger = match raw.trigger {
            abi::TRIGGER_EDGE => Trigger::Edge,
            abi::TRIGGER_LEVEL => Trigger::Level,
            t => return Err(bad(format!("line {index} has unknown trigger type {t}"))),
        };
        Ok(Self {
            index,
            name: name.to_owned(),
            trigger,
            enabled: raw.enabled != 0,
            masked: raw.masked != 0,
        })
    }
}

/// One register window that can be mapped through the char device.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Window {
    /// Window number (position in the node's reg).
    pub index: u32,
    /// Name from reg-names (for example "lw-bridge", "dma").
    pub name: String,
    /// Physical base address.
    pub phys: u64,
    /// Size in bytes (page multiple).
    pub size: u64,
    /// Offset to give mmap(); equal to `phys` (the device is indexed like /dev/mem).
    pub mmap_offset: u64,
}

impl Window {
    pub(crate) fn from_raw(raw: &RawWindowInfo) -> Self {
        Self {
            index: raw.index,
            name: abi::decode_name(&raw.name).unwrap_or("").to_owned(),
            phys: raw.phys,
            size: raw.size,
            mmap_offset: raw.mmap_offset,
        }
    }

    /// Whether `[phys, phys + len)` lies inside this window.
    pub fn contains(&self, phys: u64, len: u64) -> bool {
        phys >= self.phys && len <= self.size && phys - self.phys <= self.size - len
    }
}

/// One interrupt.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Event {
    /// Line number.
    pub line: u32,
    /// Per-line sequence number (1 = first interrupt since the driver bound).
    pub seqno: u32,
    /// CLOCK_MONOTONIC nanoseconds, taken in the hard interrupt handler.
    pub timestamp_ns: u64,
    /// The kernel dropped records for this reader right before this one.
    pub overflow: bool,
    /// The (level) line is now masked; re-arm it with [`crate::IrqDevice::enable`].
    pub masked: bool,
    /// Records of this line missing between the previous one this reader saw and this one.
    pub lost: u32,
}

impl Event {
    pub(crate) fn from_raw(raw: &RawEvent, lost: u32) -> Self {
        Self {
            line: raw.line,
            seqno: raw.seqno,
            timestamp_ns: raw.timestamp_ns,
            overflow: raw.flags & abi::EVENT_OVERFLOW != 0,
            masked: raw.flags & abi::EVENT_MASKED != 0,
            lost,
        }
    }
}

/// Counters of one line.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counters {
    /// Interrupts handled since the driver bound (= last seqno issued).
    pub interrupts: u64,
    /// Times the level line was masked by the handler.
    pub masks: u64,
    /// Records of this line this opener lost because its queue was full.
    pub dropped: u64,
}

/// What one reader has seen, counted on the user side.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ReaderStats {
    /// Events returned.
    pub events: u64,
    /// Records missing according to the sequence numbers (sum of [`Event::lost`]).
    pub lost: u64,
    /// Events that carried the overflow flag.
    pub overflow_flags: u64,
    /// Reads that returned a partial record (never from the kernel).
    pub short_reads: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_bounds_are_inclusive_of_the_last_byte_only() {
        let w = Window {
            index: 0,
            name: "dma".into(),
            phys: 0xFFE0_1000,
            size: 0x1000,
            mmap_offset: 0xFFE0_1000,
        };
        assert!(w.contains(0xFFE0_1000, 0x1000));
        assert!(w.contains(0xFFE0_1FFC, 4));
        assert!(!w.contains(0xFFE0_1FFC, 8));
        assert!(!w.contains(0xFFE0_0FFC, 4));
        assert!(!w.contains(0xFFE0_1000, 0x2000));
    }

    #[test]
    fn event_flags_decode() {
        let raw = RawEvent {
            line: 1,
            flags: abi::EVENT_MASKED,
            seqno: 9,
            padding: 0,
            timestamp_ns: 5,
        };
        let ev = Event::from_raw(&raw, 2);
        assert!(ev.masked && !ev.overflow);
        assert_eq!((ev.line, ev.seqno, ev.timestamp_ns, ev.lost), (1, 9, 5, 2));
    }
}
