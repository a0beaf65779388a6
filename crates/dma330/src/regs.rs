// SPDX-License-Identifier: MIT OR Apache-2.0
//! The DMA-330 register map (offsets in the 4 KiB frame), state codes and fault bits.
//!
//! Offsets and fields as restated in `platform.md` §B.1 and §B.5. The same map serves the
//! Cyclone V secure frame, the non-secure frame and QEMU's single frame.

/// Manager status (DSR): bits 3:0 state, 8:4 wakeup event, 9 non-secure.
pub const DSR: usize = 0x000;
/// Manager program counter.
pub const DPC: usize = 0x004;
/// Interrupt enable: bit n routes event n to irq\[n\] instead of keeping it an event.
pub const INTEN: usize = 0x020;
/// Raw event/interrupt status.
pub const INT_EVENT_RIS: usize = 0x024;
/// Masked interrupt status.
pub const INTMIS: usize = 0x028;
/// Interrupt clear (write 1s; write-only).
pub const INTCLR: usize = 0x02c;
/// Manager fault status (bit 0).
pub const FSRD: usize = 0x030;
/// Channel fault status bitmap.
pub const FSRC: usize = 0x034;
/// Manager fault type.
pub const FTRD: usize = 0x038;
/// Debug status: bit 0 busy.
pub const DBGSTATUS: usize = 0xd00;
/// Debug command: write 0 to execute DBGINST0/1.
pub const DBGCMD: usize = 0xd04;
/// Debug instruction 0: bytes 0..1 of the instruction, channel and thread selector.
pub const DBGINST0: usize = 0xd08;
/// Debug instruction 1: instruction bytes 2..5.
pub const DBGINST1: usize = 0xd0c;
/// Configuration 0: channels, peripherals, events, manager security at reset.
pub const CR0: usize = 0xe00;
/// Configuration 1: instruction cache geometry.
pub const CR1: usize = 0xe04;
/// Configuration 2: boot address.
pub const CR2: usize = 0xe08;
/// Configuration 3: non-secure events/interrupts as sampled at reset.
pub const CR3: usize = 0xe0c;
/// Configuration 4: non-secure peripheral request interfaces as sampled at reset.
pub const CR4: usize = 0xe10;
/// DMA configuration: data width, queue depths, MFIFO depth.
pub const CRD: usize = 0xe14;
/// Watchdog control.
pub const WD: usize = 0xe80;
/// periph_id_0 (four registers, one byte each).
pub const PERIPH_ID: usize = 0xfe0;
/// pcell_id_0 / component id (four registers, one byte each).
pub const PCELL_ID: usize = 0xff0;
/// Size of one register frame.
pub const FRAME_LEN: usize = 0x1000;

/// Fault type of channel `n` (FTRn).
pub const fn ftr(n: usize) -> usize {
    0x040 + 4 * n
}
/// Channel status of channel `n` (CSRn).
pub const fn csr(n: usize) -> usize {
    0x100 + 8 * n
}
/// Channel program counter of channel `n` (CPCn).
pub const fn cpc(n: usize) -> usize {
    0x104 + 8 * n
}
/// Source address of channel `n`.
pub const fn sar(n: usize) -> usize {
    0x400 + 0x20 * n
}
/// Destination address of channel `n`.
pub const fn dar(n: usize) -> usize {
    0x404 + 0x20 * n
}
/// Channel control of channel `n`.
pub const fn ccr(n: usize) -> usize {
    0x408 + 0x20 * n
}
/// Loop counter 0 of channel `n`.
pub const fn lc0(n: usize) -> usize {
    0x40c + 0x20 * n
}
/// Loop counter 1 of channel `n`.
pub const fn lc1(n: usize) -> usize {
    0x410 + 0x20 * n
}

/// The (periph_id & 0xFFFFF) every PL330 reports: part 0x330, designer 0x41 (ARM).
pub const PERIPH_ID_PART: u32 = 0x4_1330;
/// The PrimeCell component id (pcell_id_3..0).
pub const COMPONENT_ID: u32 = 0xb105_f00d;

/// State of a manager or channel thread (the low nibble of DSR / CSRn).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ThreadState {
    /// Stopped (0).
    Stopped,
    /// Executing (1).
    Executing,
    /// Cache miss (2).
    CacheMiss,
    /// Updating PC (3).
    UpdatingPc,
    /// Waiting for an event (4).
    WaitingEvent,
    /// At a barrier (5, channels only).
    AtBarrier,
    /// Queue busy (6, channels only).
    QueueBusy,
    /// Waiting for a peripheral (7, channels only).
    WaitingPeriph,
    /// Killing (8, channels only).
    Killing,
    /// Completing (9, channels only).
    Completing,
    /// Faulting and completing (14, channels only).
    FaultCompleting,
    /// Faulting (15).
    Faulting,
    /// A code the TRM does not define.
    Reserved(u8),
}

impl ThreadState {
    /// Decode the low nibble of a status register.
    pub fn from_code(code: u32) -> Self {
        match code & 0xf {
            0 => Self::Stopped,
            1 => Self::Executing,
            2 => Self::CacheMiss,
            3 => Self::UpdatingPc,
            4 => Self::WaitingEvent,
            5 => Self::AtBarrier,
            6 => Self::QueueBusy,
            7 => Self::WaitingPeriph,
            8 => Self::Killing,
            9 => Self::Completing,
            14 => Self::FaultCompleting,
            15 => Self::Faulting,
            // The mask above keeps the value below 16.
            #[allow(clippy::cast_possible_truncation)]
            other => Self::Reserved(other as u8),
        }
    }
    /// The status code.
    pub fn code(self) -> u32 {
        match self {
            Self::Stopped => 0,
            Self::Executing => 1,
            Self::CacheMiss => 2,
            Self::UpdatingPc => 3,
            Self::WaitingEvent => 4,
            Self::AtBarrier => 5,
            Self::QueueBusy => 6,
            Self::WaitingPeriph => 7,
            Self::Killing => 8,
            Self::Completing => 9,
            Self::FaultCompleting => 14,
            Self::Faulting => 15,
            Self::Reserved(c) => u32::from(c & 0xf),
        }
    }
    /// Faulting or faulting-completing.
    pub fn is_fault(self) -> bool {
        matches!(self, Self::Faulting | Self::FaultCompleting)
    }
}

/// Fault-type bits of FTRn (channel) and FTRD (manager).
pub mod fault {
    /// Undefined instruction.
    pub const UNDEF_INSTR: u32 = 1 << 0;
    /// Invalid operand.
    pub const OPERAND_INVALID: u32 = 1 << 1;
    /// Manager: DMAGO with the wrong security state.
    pub const DMAGO_ERR: u32 = 1 << 4;
    /// A non-secure thread used a secure event.
    pub const EVENT_ERR: u32 = 1 << 5;
    /// A non-secure channel used a secure peripheral.
    pub const PERIPH_ERR: u32 = 1 << 6;
    /// A non-secure channel attempted a secure AXI access.
    pub const RDWR_ERR: u32 = 1 << 7;
    /// The MFIFO was too small for the loads.
    pub const MFIFO_ERR: u32 = 1 << 12;
    /// A store found too little data in the MFIFO.
    pub const ST_DATA_UNAVAILABLE: u32 = 1 << 13;
    /// AXI error fetching an instruction.
    pub const INSTR_FETCH_ERR: u32 = 1 << 16;
    /// AXI error on a data write.
    pub const DATA_WRITE_ERR: u32 = 1 << 17;
    /// AXI error on a data read.
    pub const DATA_READ_ERR: u32 = 1 << 18;
    /// The fault came from an instruction issued through the debug interface.
    pub const DBG_INSTR: u32 = 1 << 30;
    /// Lock-up (watchdog / no progress).
    pub const LOCKUP_ERR: u32 = 1 << 31;

    const NAMES: [(u32, &str); 13] = [
        (UNDEF_INSTR, "undef_instr"),
        (OPERAND_INVALID, "operand_invalid"),
        (DMAGO_ERR, "dmago_err"),
        (EVENT_ERR, "evnt_err"),
        (PERIPH_ERR, "periph_err"),
        (RDWR_ERR, "rdwr_err"),
        (MFIFO_ERR, "mfifo_err"),
        (ST_DATA_UNAVAILABLE, "st_data_unavailable"),
        (INSTR_FETCH_ERR, "instr_fetch_err"),
        (DATA_WRITE_ERR, "data_write_err"),
        (DATA_READ_ERR, "data_read_err"),
        (DBG_INSTR, "dbg_instr"),
        (LOCKUP_ERR, "lockup_err"),
    ];

    /// Names of the bits set in a fault-type value (unknown bits as `bitN`), `|`-separated.
    pub fn describe(bits: u32) -> String {
        let mut parts: Vec<String> = Vec::new();
        for n in 0..32 {
            let bit = 1u32 << n;
            if bits & bit != 0 {
                match NAMES.iter().find(|(b, _)| *b == bit) {
                    Some((_, name)) => parts.push((*name).to_owned()),
                    None => parts.push(format!("bit{n}")),
                }
            }
        }
        if parts.is_empty() {
            "none".to_owned()
        } else {
            parts.join("|")
        }
    }
}

/// `DBGINST0` for an instruction on the manager thread: bytes 0 and 1 of the instruction.
pub fn dbginst0_manager(byte0: u8, byte1: u8) -> u32 {
    u32::from(byte1) << 24 | u32::from(byte0) << 16
}

/// `DBGINST0` for an instruction on channel `channel`'s thread.
pub fn dbginst0_channel(channel: u8, byte0: u8, byte1: u8) -> u32 {
    u32::from(byte1) << 24 | u32::from(byte0) << 16 | u32::from(channel & 7) << 8 | 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_match_the_trm_table() {
        assert_eq!(ftr(7), 0x05c);
        assert_eq!(csr(7), 0x138);
        assert_eq!(cpc(7), 0x13c);
        assert_eq!(sar(7), 0x4e0);
        assert_eq!(lc1(7), 0x4f0);
        assert_eq!(dbginst0_manager(0xa0, 3), 0x03a0_0000);
        assert_eq!(dbginst0_channel(5, 0x01, 0), 0x0001_0501);
    }

    #[test]
    fn state_codes_round_trip() {
        for code in 0..16 {
            assert_eq!(ThreadState::from_code(code).code(), code);
        }
        assert!(ThreadState::from_code(14).is_fault());
    }

    #[test]
    fn fault_names() {
        assert_eq!(fault::describe(0), "none");
        assert_eq!(
            fault::describe(fault::OPERAND_INVALID | fault::DBG_INSTR),
            "operand_invalid|dbg_instr"
        );
        assert_eq!(fault::describe(1 << 3), "bit3");
    }
}
