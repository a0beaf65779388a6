// SPDX-License-Identifier: MIT OR Apache-2.0
//! Driver tests against the register-level DMAC model and fake buses with side effects.
#![allow(clippy::tests_outside_test_module)] // an integration-test crate is all test code
#![allow(unsafe_code)] // calls Driver::start, whose contract each call site argues below

use std::time::Duration;

use dma330::driver::{DmaError, Driver, EventWaiter};
use dma330::gen::{self, CopyOptions};
use dma330::interp::{Config, Memory, VecMemory};
use dma330::isa::{Channel, Event, Insn};
use dma330::regs::{self, fault, ThreadState};
use dma330::sim::Dmac;
use fpga_regs::{BusError, RegisterBus};

const BASE: u32 = 0x3000_0000;
const PROG: u32 = BASE;
const T: Duration = Duration::from_millis(200);

fn ch(n: u16) -> Channel {
    Channel::new(n).unwrap()
}
fn ev(n: u16) -> Event {
    Event::new(n).unwrap()
}

fn sim_with(code: &[u8], cfg: Config) -> Dmac<VecMemory> {
    let mut mem = VecMemory::new(BASE, 0x40_0000);
    mem.write(PROG, code).unwrap();
    Dmac::new(mem, cfg)
}

#[test]
fn probe_reads_ids_and_configuration() {
    let d = Driver::probe(sim_with(&[], Config::cyclone_v())).unwrap();
    assert_eq!(
        (d.channels(), d.events(), d.periphs(), d.revision()),
        (8, 8, 32, 2)
    );
    let d = Driver::probe(sim_with(&[], Config::zynq_qemu())).unwrap();
    assert_eq!((d.channels(), d.events(), d.periphs()), (8, 16, 4));
}

/// A window of plain RAM: reads back what was written, no device behind it.
#[derive(Debug)]
struct Ram(std::cell::RefCell<Vec<u32>>);
impl RegisterBus for Ram {
    fn len(&self) -> usize {
        0x1000
    }
    fn read32(&self, offset: usize) -> Result<u32, BusError> {
        fpga_regs::bus::check_access(offset, 0x1000)?;
        Ok(self.0.borrow()[offset / 4])
    }
    fn write32(&self, offset: usize, value: u32) -> Result<(), BusError> {
        fpga_regs::bus::check_access(offset, 0x1000)?;
        self.0.borrow_mut()[offset / 4] = value;
        Ok(())
    }
}

#[test]
fn probe_rejects_other_devices() {
    let err = Driver::probe(Ram(vec![0; 1024].into())).unwrap_err();
    assert!(
        matches!(
            err,
            DmaError::NotPl330 {
                periph_id: 0,
                component_id: 0
            }
        ),
        "{err}"
    );
    assert_eq!(
        err.to_string(),
        "not a dma-330: periph id 0x00000000, component id 0x00000000"
    );
}

#[test]
fn start_and_wait_for_a_frame_copy() {
    let (src, dst) = (BASE + 0x1000, BASE + 0x10_0000);
    let opts = CopyOptions {
        event: Some(ev(1)),
        ..CopyOptions::default()
    };
    let code = gen::frame_copy(src, dst, &opts).unwrap();
    let sim = sim_with(&code, Config::cyclone_v());
    let data: Vec<u8> = (0..gen::FRAME_BYTES).map(|i| (i % 251) as u8).collect();
    sim.with_memory(|m| m.write(src, &data)).unwrap();
    let d = Driver::probe(&sim).unwrap();
    for round in 0..3 {
        // SAFETY: the program and both buffers live in the model's own memory, which nothing
        // else accesses while the (synchronous) model runs.
        unsafe { d.start(ch(2), PROG, Some(ev(1))) }.unwrap();
        let st = d.wait_polling(ch(2), ev(1), Duration::ZERO, T).unwrap();
        assert_eq!(st.state, ThreadState::Stopped, "round {round}");
        assert_eq!(
            (st.sar, st.dar),
            (src + gen::FRAME_BYTES, dst + gen::FRAME_BYTES)
        );
        assert_eq!(sim.read32(regs::INT_EVENT_RIS).unwrap(), 0, "event cleared");
    }
    assert!(sim.with_memory(|m| m.slice(dst, data.len()) == data.as_slice()));
    assert_eq!(sim.read32(regs::INTEN).unwrap(), 1 << 1);
}

#[test]
fn faults_are_typed_with_the_faulting_pc_and_recoverable() {
    // DMANOP; DMAMOV to register 5 (operand invalid); DMAEND.
    let code = [0x18, 0xbc, 5, 0, 0, 0, 0, 0x00];
    let sim = sim_with(&code, Config::cyclone_v());
    let d = Driver::probe(&sim).unwrap();
    // SAFETY: the program only touches the model's registers, no memory.
    unsafe { d.start(ch(0), PROG, Some(ev(0))) }.unwrap();
    let err = d.wait_polling(ch(0), ev(0), Duration::ZERO, T).unwrap_err();
    match err {
        DmaError::ChannelFault {
            channel: 0,
            fault: f,
            pc,
        } => {
            assert_eq!(f, fault::OPERAND_INVALID);
            assert_eq!(pc, PROG + 7);
        }
        other => panic!("{other}"),
    }
    assert_eq!(
        err.to_string(),
        "channel 0 fault at pc 0x30000007: operand_invalid"
    );
    // A faulted channel cannot be started until recovered.
    // SAFETY: as above.
    let busy = unsafe { d.start(ch(0), PROG, None) }.unwrap_err();
    assert!(matches!(
        busy,
        DmaError::ChannelBusy {
            channel: 0,
            state: ThreadState::Faulting
        }
    ));
    let cleared = d.recover(ch(0)).unwrap();
    assert_eq!(cleared.len(), 1);
    assert_eq!(d.status(ch(0)).unwrap().state, ThreadState::Stopped);
    assert!(d.channel_fault(ch(0)).unwrap().is_none());
}

#[test]
fn bad_buffer_address_is_a_bus_error_fault() {
    let code = gen::copy(
        0x1000,
        BASE + 0x1000,
        256,
        &CopyOptions {
            event: Some(ev(0)),
            ..CopyOptions::default()
        },
    )
    .unwrap();
    let sim = sim_with(&code, Config::cyclone_v());
    let d = Driver::probe(&sim).unwrap();
    // SAFETY: the source lies outside the model's memory; the model reports an AXI error.
    unsafe { d.start(ch(1), PROG, Some(ev(0))) }.unwrap();
    match d.wait_polling(ch(1), ev(0), Duration::ZERO, T).unwrap_err() {
        DmaError::ChannelFault { fault: f, .. } => assert!(dma330::driver::is_bus_error(f)),
        other => panic!("{other}"),
    }
}

#[test]
fn timeout_instead_of_hanging_then_kill() {
    // Waits for event 3 forever.
    let code = [
        Insn::Wfe {
            event: ev(3),
            invalidate: false,
        },
        Insn::Sev { event: ev(0) },
        Insn::End,
    ];
    let bytes: Vec<u8> = code.iter().flat_map(|i| i.to_bytes().unwrap()).collect();
    let sim = sim_with(&bytes, Config::cyclone_v());
    let d = Driver::probe(&sim).unwrap();
    // SAFETY: the program touches no memory.
    unsafe { d.start(ch(4), PROG, Some(ev(0))) }.unwrap();
    let start = std::time::Instant::now();
    let err = d
        .wait_polling(
            ch(4),
            ev(0),
            Duration::from_millis(1),
            Duration::from_millis(30),
        )
        .unwrap_err();
    assert!(start.elapsed() < Duration::from_secs(2));
    assert!(
        matches!(
            err,
            DmaError::Timeout {
                channel: 4,
                state: ThreadState::WaitingEvent,
                pc: PROG,
                ..
            }
        ),
        "{err}"
    );
    assert!(d.recover(ch(4)).unwrap().is_empty());
    assert_eq!(d.status(ch(4)).unwrap().state, ThreadState::Stopped);
}

/// A waiter standing for the interrupt path: the "interrupt" arrives after the first wait,
/// here by sending the event the program waits for.
struct Releaser<'a, B: RegisterBus> {
    driver: &'a Driver<B>,
    calls: usize,
}
impl<B: RegisterBus> EventWaiter for Releaser<'_, B> {
    fn wait_event(&mut self, _event: Event, _timeout: Duration) -> std::io::Result<bool> {
        self.calls += 1;
        self.driver
            .send_event(ev(3))
            .map_err(std::io::Error::other)?;
        Ok(true)
    }
}

#[test]
fn event_waiter_drives_completion() {
    let code = [
        Insn::Wfe {
            event: ev(3),
            invalidate: false,
        },
        Insn::Wmb,
        Insn::Sev { event: ev(0) },
        Insn::End,
    ];
    let bytes: Vec<u8> = code.iter().flat_map(|i| i.to_bytes().unwrap()).collect();
    let sim = sim_with(&bytes, Config::cyclone_v());
    let d = Driver::probe(&sim).unwrap();
    // SAFETY: the program touches no memory.
    unsafe { d.start(ch(0), PROG, Some(ev(0))) }.unwrap();
    let mut w = Releaser {
        driver: &d,
        calls: 0,
    };
    let st = d.wait(ch(0), ev(0), &mut w, T).unwrap();
    assert_eq!((st.state, w.calls), (ThreadState::Stopped, 1));
    assert_eq!(st.pc, PROG + bytes.len() as u32);
}

struct FailingWaiter;
impl EventWaiter for FailingWaiter {
    fn wait_event(&mut self, _: Event, _: Duration) -> std::io::Result<bool> {
        Err(std::io::Error::other("irq device gone"))
    }
}

#[test]
fn waiter_errors_are_reported() {
    let code = [
        Insn::Wfe {
            event: ev(3),
            invalidate: false,
        },
        Insn::End,
    ];
    let bytes: Vec<u8> = code.iter().flat_map(|i| i.to_bytes().unwrap()).collect();
    let sim = sim_with(&bytes, Config::cyclone_v());
    let d = Driver::probe(&sim).unwrap();
    // SAFETY: the program touches no memory.
    unsafe { d.start(ch(0), PROG, Some(ev(0))) }.unwrap();
    let err = d.wait(ch(0), ev(0), &mut FailingWaiter, T).unwrap_err();
    assert_eq!(
        error_report::chain(&err),
        "waiting for dma event 0 failed: irq device gone"
    );
}

/// Wraps the model and lies: claims 8 channels in CR0 while the model has 2, or keeps
/// DBGSTATUS busy.
#[derive(Debug)]
struct Lying<'a> {
    inner: &'a Dmac<VecMemory>,
    debug_busy: bool,
}
impl RegisterBus for Lying<'_> {
    fn len(&self) -> usize {
        self.inner.len()
    }
    fn read32(&self, offset: usize) -> Result<u32, BusError> {
        match offset {
            regs::CR0 => Ok(self.inner.read32(offset)? | 7 << 4),
            regs::DBGSTATUS if self.debug_busy => Ok(1),
            _ => self.inner.read32(offset),
        }
    }
    fn write32(&self, offset: usize, value: u32) -> Result<(), BusError> {
        self.inner.write32(offset, value)
    }
}

#[test]
fn manager_fault_and_busy_debug_interface() {
    let sim = sim_with(
        &[0x00],
        Config {
            channels: 2,
            ..Config::cyclone_v()
        },
    );
    let d = Driver::probe(Lying {
        inner: &sim,
        debug_busy: false,
    })
    .unwrap();
    // SAFETY: DMAGO to a channel the model lacks; nothing runs.
    let err = unsafe { d.start(ch(5), PROG, None) }.unwrap_err();
    assert!(
        matches!(err, DmaError::ManagerFault { fault: f, .. } if f == fault::OPERAND_INVALID | fault::DBG_INSTR),
        "{err}"
    );
    assert_eq!(
        err.to_string(),
        "dma330 manager fault at pc 0x00000000: operand_invalid|dbg_instr"
    );
    assert_eq!(d.recover(ch(1)).unwrap().len(), 1);
    assert!(d.manager_fault().unwrap().is_none());

    let d = Driver::probe(Lying {
        inner: &sim,
        debug_busy: true,
    })
    .unwrap();
    // SAFETY: the command is never issued.
    let err = unsafe { d.start(ch(0), PROG, None) }.unwrap_err();
    assert!(matches!(err, DmaError::DebugBusy { .. }), "{err}");
}

#[test]
fn range_checks() {
    let sim = sim_with(&[0x00], Config::zynq_qemu());
    let d = Driver::probe(&sim).unwrap();
    assert!(d.status(ch(7)).is_ok());
    // SAFETY: rejected before any register write.
    let err = unsafe { d.start(ch(0), PROG, Some(ev(20))) }.unwrap_err();
    assert!(matches!(
        err,
        DmaError::NoSuchEvent {
            event: 20,
            events: 16
        }
    ));
    let sim = sim_with(
        &[0x00],
        Config {
            channels: 2,
            ..Config::cyclone_v()
        },
    );
    let d = Driver::probe(&sim).unwrap();
    assert!(matches!(
        d.kill(ch(2)),
        Err(DmaError::NoSuchChannel {
            channel: 2,
            channels: 2
        })
    ));
}

#[test]
fn write_program_uses_aligned_words() {
    let ram = Ram(vec![0xffff_ffff; 1024].into());
    dma330::driver::write_program(&ram, 8, &[0xbc, 1, 2, 3, 4, 5, 0x00]).unwrap();
    assert_eq!(ram.read32(4).unwrap(), 0xffff_ffff);
    assert_eq!(ram.read32(8).unwrap(), 0x0302_01bc);
    assert_eq!(ram.read32(12).unwrap(), 0x0000_0504);
    assert_eq!(ram.read32(16).unwrap(), 0xffff_ffff);
    assert!(dma330::driver::write_program(&ram, 0xffc, &[0; 8]).is_err());
}

#[test]
fn non_blocking_check_for_an_event_loop() {
    let code = [
        Insn::Wfe {
            event: ev(3),
            invalidate: false,
        },
        Insn::Wmb,
        Insn::Sev { event: ev(2) },
        Insn::End,
    ];
    let bytes: Vec<u8> = code.iter().flat_map(|i| i.to_bytes().unwrap()).collect();
    let sim = sim_with(&bytes, Config::cyclone_v());
    let d = Driver::probe(&sim).unwrap();
    // SAFETY: the program touches no memory.
    unsafe { d.start(ch(6), PROG, Some(ev(2))) }.unwrap();
    assert_eq!(d.check(ch(6), ev(2)).unwrap(), None, "still waiting");
    d.send_event(ev(3)).unwrap();
    assert_eq!(sim.take_raised(), 1 << 2, "the dma2 line rose");
    let st = d.check(ch(6), ev(2)).unwrap().expect("done");
    assert_eq!(st.state, ThreadState::Stopped);
    assert_eq!(d.check(ch(6), ev(2)).unwrap(), None, "event consumed");
}
