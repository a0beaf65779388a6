// SPDX-License-Identifier: MIT OR Apache-2.0
//! Typed values of the registers in [`crate::regmap`]: decode a raw register snapshot once, or
//! build the raw value to write. Bit positions come only from the regmap fields.

use crate::regmap::{control, det_buf_config, det_last, irq, status, version};

/// Register-interface version read from [`crate::regmap::VERSION`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct Version {
    /// Major version.
    pub major: u16,
    /// Minor version.
    pub minor: u16,
}

impl Version {
    /// Decode the raw register value.
    pub const fn from_bits(raw: u32) -> Self {
        Self {
            major: version::MAJOR.get_u16(raw),
            minor: version::MINOR.get_u16(raw),
        }
    }
    /// The raw register value.
    pub const fn to_bits(self) -> u32 {
        version::MINOR.put(version::MAJOR.put(0, self.major as u32), self.minor as u32)
    }
}

impl std::fmt::Display for Version {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}.{}", self.major, self.minor)
    }
}

/// Where frames come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VideoSource {
    /// The camera attached to the FPGA.
    #[default]
    Camera,
    /// Frames written by the HPS into the frame BRAM ([`crate::regmap::REPLAY_FRAME`]).
    Replay,
}

/// Value of [`crate::regmap::CONTROL`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Control {
    /// Process frames.
    pub run: bool,
    /// Video source.
    pub source: VideoSource,
    /// Count incoming frames as dropped instead of processing them.
    pub pause: bool,
}

impl Control {
    /// Decode the raw register value (reserved bits ignored).
    pub const fn from_bits(raw: u32) -> Self {
        Self {
            run: control::RUN.is_set(raw),
            source: if control::SOURCE.is_set(raw) {
                VideoSource::Replay
            } else {
                VideoSource::Camera
            },
            pause: control::PAUSE.is_set(raw),
        }
    }
    /// The raw register value.
    pub const fn to_bits(self) -> u32 {
        let source = matches!(self.source, VideoSource::Replay);
        let v = control::RUN.put(0, self.run as u32);
        let v = control::SOURCE.put(v, source as u32);
        control::PAUSE.put(v, self.pause as u32)
    }
}

/// Value of [`crate::regmap::STATUS`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Status {
    /// The pipeline is running.
    pub running: bool,
    /// The pipeline is paused.
    pub paused: bool,
    /// Replay: the BRAM may be overwritten with the next frame.
    pub replay_ready: bool,
    /// The last completed detection slot was truncated.
    pub det_overflow: bool,
}

impl Status {
    /// Decode the raw register value.
    pub const fn from_bits(raw: u32) -> Self {
        Self {
            running: status::RUNNING.is_set(raw),
            paused: status::PAUSED.is_set(raw),
            replay_ready: status::REPLAY_READY.is_set(raw),
            det_overflow: status::DET_OVERFLOW.is_set(raw),
        }
    }
    /// The raw register value (used by models of the FPGA).
    pub const fn to_bits(self) -> u32 {
        let v = status::RUNNING.put(0, self.running as u32);
        let v = status::PAUSED.put(v, self.paused as u32);
        let v = status::REPLAY_READY.put(v, self.replay_ready as u32);
        status::DET_OVERFLOW.put(v, self.det_overflow as u32)
    }
}

/// Geometry of the detection ring in DDR ([`crate::regmap::DET_BUF_CONFIG`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DetBufConfig {
    /// 32-bit words per slot, including the terminating zero word.
    pub slot_words: u16,
    /// Number of slots.
    pub slots: u8,
}

impl DetBufConfig {
    /// Decode the raw register value.
    pub const fn from_bits(raw: u32) -> Self {
        Self {
            slot_words: det_buf_config::SLOT_WORDS.get_u16(raw),
            slots: det_buf_config::SLOTS.get_u8(raw),
        }
    }
    /// The raw register value.
    pub const fn to_bits(self) -> u32 {
        let v = det_buf_config::SLOT_WORDS.put(0, self.slot_words as u32);
        det_buf_config::SLOTS.put(v, self.slots as u32)
    }
    /// Whether the FPGA writes detections with this geometry (`slot_words >= 2`, `slots >= 1`).
    pub const fn is_usable(self) -> bool {
        self.slot_words >= 2 && self.slots >= 1
    }
    /// Bytes of one slot.
    pub const fn slot_bytes(self) -> usize {
        self.slot_words as usize * 4
    }
    /// Bytes of the whole ring.
    pub const fn ring_bytes(self) -> usize {
        self.slot_bytes() * self.slots as usize
    }
    /// Byte offset of slot `slot` from the ring base.
    pub const fn slot_offset(self, slot: u8) -> usize {
        self.slot_bytes() * slot as usize
    }
}

/// Value of [`crate::regmap::DET_LAST`]: the slot the FPGA completed last.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DetLast {
    /// Detection words in the slot, terminator excluded.
    pub count: u16,
    /// Slot index.
    pub slot: u8,
    /// The slot filled up and detections were lost.
    pub truncated: bool,
}

impl DetLast {
    /// Decode the raw register value.
    pub const fn from_bits(raw: u32) -> Self {
        Self {
            count: det_last::COUNT.get_u16(raw),
            slot: det_last::SLOT.get_u8(raw),
            truncated: det_last::TRUNCATED.is_set(raw),
        }
    }
    /// The raw register value (used by models of the FPGA).
    pub const fn to_bits(self) -> u32 {
        let v = det_last::COUNT.put(0, self.count as u32);
        let v = det_last::SLOT.put(v, self.slot as u32);
        det_last::TRUNCATED.put(v, self.truncated as u32)
    }
}

/// A set of interrupt sources (bits of IRQ_STATUS / IRQ_MASK / IRQ_EDGE).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct IrqSet(u32);

impl IrqSet {
    /// No source.
    pub const NONE: IrqSet = IrqSet(0);
    /// A camera frame is stored in the frame BRAM.
    pub const FRAME: IrqSet = IrqSet(irq::FRAME.mask());
    /// A frame's detection words are in DDR.
    pub const DETECTIONS: IrqSet = IrqSet(irq::DETECTIONS.mask());
    /// The replay frame in BRAM has been consumed.
    pub const REPLAY: IrqSet = IrqSet(irq::REPLAY.mask());
    /// Every source.
    pub const ALL: IrqSet = IrqSet(irq::FRAME.mask() | irq::DETECTIONS.mask() | irq::REPLAY.mask());

    /// Decode a raw register value; bits of unknown sources are dropped.
    pub const fn from_bits(raw: u32) -> Self {
        IrqSet(raw & Self::ALL.0)
    }
    /// The raw register value.
    pub const fn bits(self) -> u32 {
        self.0
    }
    /// Union.
    pub const fn union(self, other: IrqSet) -> IrqSet {
        IrqSet(self.0 | other.0)
    }
    /// Intersection.
    pub const fn intersection(self, other: IrqSet) -> IrqSet {
        IrqSet(self.0 & other.0)
    }
    /// Whether every source in `other` is in `self`.
    pub const fn contains(self, other: IrqSet) -> bool {
        self.0 & other.0 == other.0
    }
    /// Whether the set is empty.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }
    /// Name of the kmod line a single source is wired to ("frame", "detections", "replay").
    pub const fn line_name(self) -> Option<&'static str> {
        match self {
            IrqSet::FRAME => Some("frame"),
            IrqSet::DETECTIONS => Some("detections"),
            IrqSet::REPLAY => Some("replay"),
            _ => None,
        }
    }
}

impl std::ops::BitOr for IrqSet {
    type Output = IrqSet;
    fn bitor(self, rhs: IrqSet) -> IrqSet {
        self.union(rhs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::regmap;

    #[test]
    fn control_roundtrips_every_combination() {
        for raw in 0..8u32 {
            assert_eq!(Control::from_bits(raw).to_bits(), raw);
        }
        let c = Control {
            run: true,
            source: VideoSource::Replay,
            pause: false,
        };
        assert_eq!(c.to_bits(), 0b011);
        assert_eq!(Control::from_bits(0xFFFF_FFF8), Control::default());
    }

    #[test]
    fn status_det_last_and_config_roundtrip() {
        for raw in 0..16u32 {
            assert_eq!(Status::from_bits(raw).to_bits(), raw);
        }
        let d = DetLast {
            count: 0xBEEF,
            slot: 7,
            truncated: true,
        };
        assert_eq!(d.to_bits(), 0x8007_BEEF);
        assert_eq!(DetLast::from_bits(d.to_bits()), d);
        let c = DetBufConfig {
            slot_words: 8192,
            slots: 4,
        };
        assert_eq!(DetBufConfig::from_bits(c.to_bits()), c);
        assert_eq!(c.ring_bytes(), 4 * 8192 * 4);
        assert_eq!(c.slot_offset(3), 3 * 8192 * 4);
        assert!(c.is_usable());
        assert!(!DetBufConfig {
            slot_words: 1,
            slots: 4
        }
        .is_usable());
        assert!(!DetBufConfig {
            slot_words: 16,
            slots: 0
        }
        .is_usable());
    }

    #[test]
    fn version_and_irq_sets() {
        let v = Version::from_bits(regmap::VERSION.reset);
        assert_eq!(
            v,
            Version {
                major: regmap::VERSION_MAJOR,
                minor: regmap::VERSION_MINOR
            }
        );
        assert_eq!(v.to_string(), "1.0");
        assert_eq!(Version::from_bits(0x0002_0003).to_bits(), 0x0002_0003);
        assert_eq!(IrqSet::ALL.bits(), 0b111);
        assert_eq!(IrqSet::from_bits(0xFFFF_FFFF), IrqSet::ALL);
        assert!((IrqSet::FRAME | IrqSet::REPLAY).contains(IrqSet::REPLAY));
        assert!(!IrqSet::FRAME.contains(IrqSet::DETECTIONS));
        assert_eq!(IrqSet::DETECTIONS.line_name(), Some("detections"));
        assert_eq!(IrqSet::ALL.line_name(), None);
    }
}
