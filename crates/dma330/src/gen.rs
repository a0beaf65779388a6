// SPDX-License-Identifier: MIT OR Apache-2.0
//! Program generators: memory copies of any length, frame copies, peripheral-paced transfers
//! and the completion-event epilogue.
//!
//! Copies keep every beat aligned, so the unaligned-burst rules of AXI (a first beat that
//! stops at the next size boundary) never apply: the widest beat `s` with `src ≡ dst (mod s)`
//! is chosen, a head of single bytes aligns both addresses, then bursts of `s × 16` bytes run
//! in nested loops, then one shorter burst, then a tail of single bytes.

use crate::asm::{AsmError, ProgramBuilder};
use crate::ccr::{BeatSize, Ccr, Side, CACHE_BUFFERABLE, PROT_PRIVILEGED};
use crate::isa::{Cond, Event, Insn, MovReg, Periph, PeriphCond, WfpMode};

/// Bytes in one camera frame (752 × 480, 8-bit grey; defined in `fpga_regs::map`).
#[allow(clippy::cast_possible_truncation)] // 360 960 fits u32
pub const FRAME_BYTES: u32 = fpga_regs::map::FRAME_BYTES as u32;

/// Options shared by the generators.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CopyOptions {
    /// Widest beat used (the Cyclone V DMAC's AXI master is 64-bit: 8 bytes).
    pub max_beat: BeatSize,
    /// Beats per full burst (1..=16).
    pub burst_len: u8,
    /// AxPROT bits for both sides.
    pub prot: u8,
    /// AxCACHE bits for both sides.
    pub cache: u8,
    /// Signal this event when done (`DMAWMB; DMASEV e` before `DMAEND`).
    pub event: Option<Event>,
    /// Wrap every load/store pair in `DMARMB`/`DMAWMB`: the r0p0 lock-up erratum workaround
    /// Linux applies when periph_id reports revision 0.
    pub barrier_per_burst: bool,
}

impl Default for CopyOptions {
    fn default() -> Self {
        CopyOptions {
            max_beat: BeatSize::B8,
            burst_len: 16,
            prot: PROT_PRIVILEGED,
            cache: CACHE_BUFFERABLE,
            event: None,
            barrier_per_burst: false,
        }
    }
}

impl CopyOptions {
    fn ccr(&self, beat: BeatSize, len: u8, src_inc: bool, dst_inc: bool) -> Result<u32, AsmError> {
        let side = |increment| Side {
            increment,
            beat,
            burst_len: len,
            prot: self.prot,
            cache: self.cache,
        };
        let ccr = Ccr {
            src: side(src_inc),
            dst: side(dst_inc),
            swap: crate::ccr::EndianSwap::None,
        };
        Ok(ccr.bits()?)
    }
}

fn ldst(b: &mut ProgramBuilder, barrier: bool) -> Result<(), AsmError> {
    if barrier {
        b.push(Insn::Rmb)?;
    }
    b.push(Insn::Ld { cond: Cond::Always })?
        .push(Insn::St { cond: Cond::Always })?;
    if barrier {
        b.push(Insn::Wmb)?;
    }
    Ok(())
}

/// `DMAMOV SAR, src; DMAMOV DAR, dst`: where a transfer starts.
pub fn set_addresses(b: &mut ProgramBuilder, src: u32, dst: u32) -> Result<(), AsmError> {
    b.push(Insn::Mov {
        reg: MovReg::Sar,
        imm: src,
    })?;
    b.push(Insn::Mov {
        reg: MovReg::Dar,
        imm: dst,
    })?;
    Ok(())
}

/// Append the epilogue: `DMAWMB; DMASEV e` if an event is requested, then `DMAEND`.
pub fn finish_with_event(b: &mut ProgramBuilder, event: Option<Event>) -> Result<(), AsmError> {
    if let Some(event) = event {
        // The barrier makes the event mean "all writes have completed", not "issued".
        b.push(Insn::Wmb)?.push(Insn::Sev { event })?;
    }
    b.push(Insn::End)?;
    Ok(())
}

fn check_range(addr: u32, len: u32) -> Result<(), AsmError> {
    // Ending exactly at 4 GiB is fine; going past it would wrap to address 0.
    if u64::from(addr) + u64::from(len) > 1 << 32 {
        return Err(AsmError::AddressWrap { addr, len });
    }
    Ok(())
}

/// Append the body of a `len`-byte memory copy from `src` to `dst` (sets SAR/DAR/CCR).
pub fn emit_copy(
    b: &mut ProgramBuilder,
    src: u32,
    dst: u32,
    len: u32,
    opts: &CopyOptions,
) -> Result<(), AsmError> {
    check_range(src, len)?;
    check_range(dst, len)?;
    set_addresses(b, src, dst)?;
    let mut beat = opts.max_beat.min(BeatSize::B8);
    while beat > BeatSize::B1 && (src ^ dst) % beat.bytes() != 0 {
        beat = BeatSize::from_bytes(beat.bytes() / 2)?;
    }
    let s = beat.bytes();
    let head = ((s - src % s) % s).min(len);
    let body = len - head;
    let burst = s * u32::from(opts.burst_len);
    let (bursts, rest) = (body / burst, body % burst);
    let (rem_beats, tail) = (rest / s, rest % s);
    let chunks = [
        (BeatSize::B1, head, 1),
        (beat, opts.burst_len.into(), bursts),
        (beat, rem_beats, 1),
        (BeatSize::B1, tail, 1),
    ];
    for (chunk_beat, beats, times) in chunks {
        if beats == 0 || times == 0 {
            continue;
        }
        // beats <= 16 for every chunk: head/tail < 8, rem_beats < burst_len.
        #[allow(clippy::cast_possible_truncation)]
        let ccr = opts.ccr(chunk_beat, beats as u8, true, true)?;
        b.push(Insn::Mov {
            reg: MovReg::Ccr,
            imm: ccr,
        })?;
        b.repeat(times, |b| ldst(b, opts.barrier_per_burst))?;
    }
    Ok(())
}

/// A complete program copying `len` bytes from `src` to `dst`.
pub fn copy(src: u32, dst: u32, len: u32, opts: &CopyOptions) -> Result<Vec<u8>, AsmError> {
    let mut b = ProgramBuilder::new();
    emit_copy(&mut b, src, dst, len, opts)?;
    finish_with_event(&mut b, opts.event)?;
    b.finish()
}

/// A complete program copying one 752 × 480 frame (BRAM → DDR or DDR → BRAM alike).
pub fn frame_copy(src: u32, dst: u32, opts: &CopyOptions) -> Result<Vec<u8>, AsmError> {
    copy(src, dst, FRAME_BYTES, opts)
}

/// Direction of a peripheral-paced transfer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PeriphDirection {
    /// The peripheral's data register (fixed address) to memory (incrementing).
    FromPeriph,
    /// Memory (incrementing) to the peripheral's data register (fixed address).
    ToPeriph,
}

/// A program moving `len` bytes between memory and a peripheral, one burst per request on
/// request line `periph`: `DMAFLUSHP p`, then per burst `DMAWFP p, burst` and a load/store pair
/// whose peripheral side (`DMALDPB`/`DMASTPB`) acknowledges the request. `len` must be a
/// multiple of the burst (`max_beat × burst_len` bytes); the FPGA side raises one burst request
/// per burst.
pub fn periph_transfer(
    dir: PeriphDirection,
    periph: Periph,
    periph_addr: u32,
    mem_addr: u32,
    len: u32,
    opts: &CopyOptions,
) -> Result<Vec<u8>, AsmError> {
    let beat = opts.max_beat;
    let burst = beat.bytes() * u32::from(opts.burst_len);
    if len % burst != 0 {
        return Err(AsmError::Length { len, burst });
    }
    for addr in [periph_addr, mem_addr] {
        if addr % beat.bytes() != 0 {
            return Err(AsmError::Misaligned {
                addr,
                beat: beat.bytes(),
            });
        }
    }
    check_range(mem_addr, len)?;
    let (src, dst, src_inc) = match dir {
        PeriphDirection::FromPeriph => (periph_addr, mem_addr, false),
        PeriphDirection::ToPeriph => (mem_addr, periph_addr, true),
    };
    let mut b = ProgramBuilder::new();
    set_addresses(&mut b, src, dst)?;
    let ccr = opts.ccr(beat, opts.burst_len, src_inc, !src_inc)?;
    b.push(Insn::Mov {
        reg: MovReg::Ccr,
        imm: ccr,
    })?;
    b.push(Insn::FlushP { periph })?;
    b.repeat(len / burst, |b| {
        b.push(Insn::Wfp {
            periph,
            mode: WfpMode::Burst,
        })?;
        match dir {
            PeriphDirection::FromPeriph => b
                .push(Insn::LdP {
                    cond: PeriphCond::Burst,
                    periph,
                })?
                .push(Insn::St { cond: Cond::Always })?,
            PeriphDirection::ToPeriph => {
                b.push(Insn::Ld { cond: Cond::Always })?.push(Insn::StP {
                    cond: PeriphCond::Burst,
                    periph,
                })?
            }
        };
        Ok(())
    })?;
    finish_with_event(&mut b, opts.event)?;
    b.finish()
}
