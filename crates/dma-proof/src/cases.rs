// SPDX-License-Identifier: MIT OR Apache-2.0
//! The case list: copies from 1 byte to 1 MiB at odd sizes and alignments, other beat and
//! burst shapes, nested loops with `DMAADDH` strides, 752 × 480 frames, `DMASTZ`, event
//! routing; the faulting programs are in [`crate::faults`].
//!
//! Every completing case ends with `DMAWMB; DMASEV e; DMAEND` and rotates its channel and
//! event over 0..7, so every `dmaN` interrupt line carries completions.

use dma330::asm::ProgramBuilder;
use dma330::ccr::{BeatSize, Ccr};
use dma330::gen::{self, CopyOptions, FRAME_BYTES};
use dma330::interp::Config;
use dma330::isa::{AddrReg, Cond, LoopReg, MovReg};
use dma330::{AsmError, Event, Insn};

use crate::case::{copy_oracle, zero_oracle, Case, Fill, Region, Step};
use crate::error::ProofError;

/// Bytes of canary kept around every destination.
pub const GUARD: u32 = 64;

/// Where the cases put things, and what the DMAC under test is.
#[derive(Debug, Clone, Copy)]
pub struct Layout {
    /// Physical base of the arena (programs at +0, sources at +1 MiB, destinations at +3 MiB).
    pub base: u32,
    /// A physical address with no memory behind it (for the bus-error cases).
    pub bad_addr: u32,
    /// The DMAC's configuration (events and peripherals decide which operands are invalid).
    pub cfg: Config,
}

/// Bytes of arena the cases use.
pub const ARENA_LEN: usize = 0x50_0000;

impl Layout {
    /// Program `n`'s address.
    pub fn prog(&self, n: u32) -> u32 {
        self.base + n * 0x1000
    }
    /// The source buffer.
    pub fn src(&self) -> u32 {
        self.base + 0x10_0000
    }
    /// The destination buffer.
    pub fn dst(&self) -> u32 {
        self.base + 0x30_0000
    }
}

fn build(
    name: &str,
    f: impl FnOnce(&mut ProgramBuilder) -> Result<(), AsmError>,
) -> Result<Vec<u8>, ProofError> {
    let mut b = ProgramBuilder::new();
    f(&mut b)
        .and_then(|()| b.finish())
        .map_err(|source| ProofError::Build {
            case: name.to_owned(),
            source,
        })
}

fn ev(n: u8) -> Event {
    Event::new(u16::from(n)).expect("events 0..7 exist")
}

/// Source region covering `[src, src + len)` from the buffer start, and destination region
/// with guards.
fn regions(l: &Layout, seed: u32, src_end: u32, dst_end: u32) -> Vec<Region> {
    let src_len = (src_end - l.src()).next_multiple_of(4) as usize;
    let dst_len = (dst_end + GUARD - (l.dst() - GUARD)).next_multiple_of(4) as usize;
    vec![
        Region {
            name: "src",
            addr: l.src(),
            len: src_len.max(4),
            fill: Fill::Random(seed),
        },
        Region {
            name: "dst",
            addr: l.dst() - GUARD,
            len: dst_len,
            fill: Fill::Random(seed ^ 0x5a5a_5a5a),
        },
    ]
}

/// A run-to-completion case on `channel` with completion event `event`.
pub fn completing(
    name: String,
    programs: Vec<(u32, Vec<u8>)>,
    regions: Vec<Region>,
    ch: u8,
    e: u8,
) -> Case {
    Case {
        name,
        programs,
        regions,
        steps: vec![Step::Run {
            channel: ch,
            program: 0,
            event: e,
        }],
        oracle: copy_oracle,
        divergence: None,
        blocks: Vec::new(),
        fault_bits: 0,
    }
}

/// A copy of `len` bytes at offsets `so`/`do_` into the buffers, made by `gen::copy`.
pub fn copy_case(
    l: &Layout,
    idx: u32,
    len: u32,
    so: u32,
    do_: u32,
    opts: CopyOptions,
    tag: &str,
) -> Result<Case, ProofError> {
    let (ch, e) = ((idx % 8) as u8, ((idx / 8 + idx) % 8) as u8);
    let (src, dst) = (l.src() + so, l.dst() + do_);
    let name = format!("copy{tag}-{len}-s{so}-d{do_}");
    let opts = CopyOptions {
        event: Some(ev(e)),
        ..opts
    };
    let prog = gen::copy(src, dst, len, &opts).map_err(|source| ProofError::Build {
        case: name.clone(),
        source,
    })?;
    let mut c = completing(
        name,
        vec![(l.prog(0), prog)],
        regions(l, idx + 1, src + len, dst + len),
        ch,
        e,
    );
    c.blocks = vec![(src, dst, len as usize)];
    Ok(c)
}

/// Copies: every size against several alignments, 1 MiB, beat/burst variants, frames.
pub fn copies(l: &Layout) -> Result<Vec<Case>, ProofError> {
    const LENS: [u32; 25] = [
        1, 2, 3, 4, 5, 7, 8, 9, 15, 16, 17, 31, 32, 33, 127, 128, 129, 255, 256, 1000, 4095, 4096,
        4097, 65535, 65539,
    ];
    const OFFS: [(u32, u32); 5] = [(0, 0), (1, 1), (3, 5), (6, 2), (4, 0)];
    let mut out = Vec::new();
    let mut idx = 0;
    for len in LENS {
        for (so, d) in OFFS {
            out.push(copy_case(l, idx, len, so, d, CopyOptions::default(), "")?);
            idx += 1;
        }
    }
    for (len, so, d) in [(1 << 20, 0, 0), (1 << 20, 3, 5), ((1 << 20) - 1, 1, 0)] {
        out.push(copy_case(l, idx, len, so, d, CopyOptions::default(), "")?);
        idx += 1;
    }
    let shapes = [
        (
            "-b4x4",
            CopyOptions {
                max_beat: BeatSize::B4,
                burst_len: 4,
                ..CopyOptions::default()
            },
        ),
        (
            "-b1x16",
            CopyOptions {
                max_beat: BeatSize::B1,
                burst_len: 16,
                ..CopyOptions::default()
            },
        ),
        (
            "-b2x1",
            CopyOptions {
                max_beat: BeatSize::B2,
                burst_len: 1,
                ..CopyOptions::default()
            },
        ),
        (
            "-barrier",
            CopyOptions {
                barrier_per_burst: true,
                ..CopyOptions::default()
            },
        ),
    ];
    for (tag, opts) in shapes {
        for (len, so, d) in [(1000, 0, 0), (4097, 2, 7)] {
            out.push(copy_case(l, idx, len, so, d, opts, tag)?);
            idx += 1;
        }
    }
    // Frames: BRAM-sized copies, aligned and with the destination off by 2.
    for (so, d) in [(0, 0), (0, 2)] {
        let mut c = copy_case(l, idx, FRAME_BYTES, so, d, CopyOptions::default(), "")?;
        c.name = format!("frame-752x480-s{so}-d{d}");
        out.push(c);
        idx += 1;
    }
    Ok(out)
}

fn mov(reg: MovReg, imm: u32) -> Insn {
    Insn::Mov { reg, imm }
}

/// `rows` × `cols` blocks of `width` bytes: nested LC1/LC0 loops, strides by `DMAADDH`.
fn strided(
    l: &Layout,
    idx: u32,
    rows: u8,
    cols: u8,
    width: u8,
    sstride: u16,
    dstride: u16,
) -> Result<Case, ProofError> {
    let name = format!("nested-{rows}x{cols}x{width}-stride{sstride}/{dstride}");
    let (src, dst) = (l.src() + 8, l.dst() + 16);
    let (ch, e) = ((idx % 8) as u8, (idx % 8) as u8);
    // width bytes = one burst of width/8 eight-byte beats.
    let beats = width / 8;
    let ccr = Ccr::mem_to_mem(BeatSize::B8, beats)
        .bits()
        .map_err(|e| ProofError::Build {
            case: name.clone(),
            source: AsmError::from(e),
        })?;
    let row_skip = sstride - u16::from(cols) * u16::from(width);
    let prog = build(&name, |b| {
        gen::set_addresses(b, src, dst)?;
        b.push(mov(MovReg::Ccr, ccr))?;
        let outer = b.loop_begin(LoopReg::Lc1, u32::from(rows))?;
        let inner = b.loop_begin(LoopReg::Lc0, u32::from(cols))?;
        b.push(Insn::Ld { cond: Cond::Always })?
            .push(Insn::St { cond: Cond::Always })?;
        b.loop_end(inner)?;
        b.push(Insn::AddH {
            reg: AddrReg::Sar,
            imm: row_skip,
        })?;
        b.push(Insn::AddH {
            reg: AddrReg::Dar,
            imm: dstride - u16::from(cols) * u16::from(width),
        })?;
        b.loop_end(outer)?;
        gen::finish_with_event(b, Some(ev(e)))
    })?;
    let span = |stride: u16| u32::from(rows) * u32::from(stride);
    let mut c = completing(
        name,
        vec![(l.prog(0), prog)],
        regions(l, idx + 7, src + span(sstride), dst + span(dstride)),
        ch,
        e,
    );
    let row = usize::from(cols) * usize::from(width);
    c.blocks = (0..u32::from(rows))
        .map(|r| {
            (
                src + r * u32::from(sstride),
                dst + r * u32::from(dstride),
                row,
            )
        })
        .collect();
    Ok(c)
}

/// Loops, `DMAADDH`, `DMASTZ` and event routing.
pub fn programs(l: &Layout) -> Result<Vec<Case>, ProofError> {
    let mut out = vec![
        strided(l, 1, 12, 1, 40, 104, 64)?,
        strided(l, 2, 3, 4, 16, 200, 72)?,
        strided(l, 3, 200, 2, 8, 40, 24)?,
    ];
    // DMASTZ: 10 aligned bursts of 8 × 16 bytes, then 2 bursts of 4-byte beats × 3 at dst+2,
    // where the first beat of each burst stops at the next word (QEMU's and the AXI rule).
    for ((off, beat, len, times), idx) in
        [(0u32, BeatSize::B8, 16u8, 10u32), (2, BeatSize::B4, 3, 2)]
            .into_iter()
            .zip(0u8..)
    {
        let name = format!("stz-{}x{}x{times}-d{off}", beat.bytes(), len);
        let dst = l.dst() + off;
        let e = 3 + idx;
        let ccr = Ccr::mem_to_mem(beat, len)
            .bits()
            .map_err(|err| ProofError::Build {
                case: name.clone(),
                source: AsmError::from(err),
            })?;
        let prog = build(&name, |b| {
            // SAR is set too: channel registers survive between runs on the hardware.
            gen::set_addresses(b, l.src(), dst)?;
            b.push(mov(MovReg::Ccr, ccr))?;
            b.repeat(times, |b| b.push(Insn::StZ).map(|_| ()))?;
            gen::finish_with_event(b, Some(ev(e)))
        })?;
        let burst = beat.bytes() * u32::from(len);
        let mut c = completing(
            name,
            vec![(l.prog(0), prog)],
            regions(l, 40 + u32::from(idx), l.src() + 4, dst + burst * times),
            e,
            e,
        );
        c.regions.remove(0);
        c.oracle = zero_oracle;
        // Each burst zeroes from its start up to its end, minus the misalignment of the start.
        c.blocks = (0..times)
            .map(|t| {
                let a = dst + t * burst;
                (0, a, (burst - (a % beat.bytes())) as usize)
            })
            .collect();
        out.push(c);
    }
    // An extra DMASEV on an event that is not routed to an interrupt: only the completion
    // event may raise one.
    let name = "sev-unrouted-6-then-5".to_string();
    let (src, dst) = (l.src(), l.dst());
    let prog = build(&name, |b| {
        b.push(Insn::Sev { event: ev(6) })?;
        gen::emit_copy(b, src, dst, 64, &CopyOptions::default())?;
        gen::finish_with_event(b, Some(ev(5)))
    })?;
    let mut c = completing(
        name,
        vec![(l.prog(0), prog)],
        regions(l, 50, src + 64, dst + 64),
        5,
        5,
    );
    c.blocks = vec![(src, dst, 64)];
    c.oracle = |case, out| {
        copy_oracle(case, out)?;
        match out.irq_events {
            0x20 => Ok(()),
            other => Err(format!(
                "interrupts {other:#x}, expected only event 5 (0x20)"
            )),
        }
    };
    out.push(c);
    Ok(out)
}
