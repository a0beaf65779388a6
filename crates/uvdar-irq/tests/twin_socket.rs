// SPDX-License-Identifier: MIT OR Apache-2.0
//! `IrqDevice` against the twin's SOCK_SEQPACKET protocol, served by `endpoint`.
// An integration test is its own crate: its #[test]s are the module under test.
#![allow(clippy::tests_outside_test_module)]

use std::path::PathBuf;
use std::thread;
use std::time::Duration;

use uvdar_irq::abi::{RawEvent, EVENT_MASKED, EVENT_OVERFLOW};
use uvdar_irq::endpoint::{EndpointConn, EndpointListener};
use uvdar_irq::{IrqDevice, IrqError, Trigger};

const LINES: &[(&str, Trigger)] = &[
    ("frame", Trigger::Edge),
    ("detections", Trigger::Edge),
    ("replay", Trigger::Level),
];
const WINDOWS: &[(&str, u64, u64)] = &[("fpga", 0xFF20_0000, 0x20_0000)];
const T: Option<Duration> = Some(Duration::from_secs(5));

fn sock_path(name: &str) -> PathBuf {
    let p = std::env::temp_dir().join(format!("uvdar-irq-{}-{name}.sock", std::process::id()));
    let _ = std::fs::remove_file(&p);
    p
}

fn ev(line: u32, seqno: u32, ts: u64) -> RawEvent {
    RawEvent {
        line,
        flags: 0,
        seqno,
        padding: 0,
        timestamp_ns: ts,
    }
}

/// Bind at a fresh path, serve one connection with `serve` in a thread, connect.
fn serve<F>(name: &str, serve: F) -> (IrqDevice, thread::JoinHandle<()>, PathBuf)
where
    F: FnOnce(EndpointConn) + Send + 'static,
{
    let path = sock_path(name);
    let listener = EndpointListener::bind(&path).unwrap();
    let h = thread::spawn(move || serve(listener.accept().unwrap()));
    let dev = IrqDevice::open(&path).unwrap();
    (dev, h, path)
}

#[test]
fn the_window_table_follows_and_a_re_arm_reaches_the_endpoint() {
    let (mut dev, h, path) = serve("windows", |c| {
        c.send_line_table(LINES).unwrap();
        c.send_window_table(WINDOWS).unwrap();
        // Wait for the reader's re-arms of the level line.
        let mut got = Vec::new();
        for _ in 0..500 {
            while let Some(ctl) = c.recv_control().unwrap() {
                got.push((ctl.op, ctl.line));
            }
            if !got.is_empty() {
                break;
            }
            thread::sleep(Duration::from_millis(10));
        }
        assert_eq!(got, [(uvdar_irq::abi::CONTROL_ENABLE, 2)]);
    });
    let w = &dev.windows()[0];
    assert_eq!(
        (w.name.as_str(), w.phys, w.size),
        ("fpga", 0xFF20_0000, 0x20_0000)
    );
    // Only the level line ("replay") is re-armed.
    dev.rearm_masked().unwrap();
    h.join().unwrap();
    assert!(
        dev.disable(0).is_err(),
        "disable stays unsupported on the socket"
    );
    std::fs::remove_file(path).unwrap();
}

#[test]
fn a_missing_or_malformed_window_table_is_refused() {
    let path = sock_path("badwin");
    let listener = EndpointListener::bind(&path).unwrap();
    let h = thread::spawn(move || {
        let c = listener.accept().unwrap();
        c.send_line_table(LINES).unwrap();
        c.send_packet(&[0u8; 50]).unwrap();
        thread::sleep(Duration::from_millis(200));
    });
    match IrqDevice::open(&path) {
        Err(IrqError::BadLineTable { reason }) => assert!(reason.contains("50 bytes"), "{reason}"),
        other => panic!("expected BadLineTable, got {other:?}"),
    }
    h.join().unwrap();
    std::fs::remove_file(path).unwrap();
}

#[test]
fn line_table_events_gaps_and_hang_up() {
    let (mut dev, h, path) = serve("basic", |c| {
        c.send_line_table(LINES).unwrap();
        c.send_window_table(WINDOWS).unwrap();
        for (line, seq) in [(0, 1), (0, 2), (1, 7), (0, 5), (1, 8)] {
            c.send_event(&ev(line, seq, u64::from(seq) * 1000)).unwrap();
        }
        let mut flagged = ev(2, 1, 9000);
        flagged.flags = EVENT_OVERFLOW | EVENT_MASKED;
        c.send_event(&flagged).unwrap();
    });
    assert!(dev.is_twin());
    assert_eq!(dev.lines().len(), 3);
    assert_eq!(dev.line("replay").unwrap().trigger, Trigger::Level);
    assert_eq!(dev.line("detections").unwrap().index, 1);
    let err = dev.line("nope").unwrap_err();
    assert!(matches!(err, IrqError::UnknownLine { .. }), "{err}");
    assert!(err.to_string().contains("frame,detections,replay"), "{err}");

    let mut got = Vec::new();
    while got.len() < 6 {
        got.push(dev.next_event(T).unwrap().expect("event before timeout"));
    }
    let lost: Vec<u32> = got.iter().map(|e| e.lost).collect();
    // frame: 1, 2, then 5 (3 and 4 missing); detections: first seen at 7, then 8.
    assert_eq!(lost, [0, 0, 0, 2, 0, 0]);
    assert_eq!(got[2].timestamp_ns, 7000);
    assert!(got[5].overflow && got[5].masked && !got[0].masked);
    let stats = dev.stats();
    assert_eq!((stats.events, stats.lost, stats.overflow_flags), (6, 2, 1));
    let c = dev.counters(0).unwrap();
    assert_eq!((c.interrupts, c.dropped), (5, 2));

    h.join().unwrap();
    // The server's socket closed: after the queue drains, the device is gone.
    let err = dev.next_event(T).unwrap_err();
    assert!(matches!(err, IrqError::DeviceGone), "{err}");
    std::fs::remove_file(path).unwrap();
}

#[test]
fn packets_that_are_not_one_record_are_reported() {
    for (name, len) in [("short", 23usize), ("long", 25)] {
        let (mut dev, h, path) = serve(name, move |c| {
            c.send_line_table(LINES).unwrap();
            c.send_window_table(WINDOWS).unwrap();
            c.send_packet(&vec![0u8; len]).unwrap();
        });
        let err = dev.next_event(T).unwrap_err();
        assert!(
            matches!(err, IrqError::ShortRead { got, record: 24 } if got == len.min(25)),
            "{name}: {err}"
        );
        assert_eq!(dev.stats().short_reads, 1);
        h.join().unwrap();
        std::fs::remove_file(path).unwrap();
    }
}

#[test]
fn events_for_unknown_lines_and_control_ops_are_errors() {
    let (mut dev, h, path) = serve("badline", |c| {
        c.send_line_table(LINES).unwrap();
        c.send_window_table(WINDOWS).unwrap();
        c.send_event(&ev(3, 1, 1)).unwrap();
    });
    let err = dev.next_event(T).unwrap_err();
    assert!(
        matches!(err, IrqError::BadEventLine { line: 3, count: 3 }),
        "{err}"
    );
    assert!(matches!(
        dev.disable(0),
        Err(IrqError::Unsupported { op: "disable" })
    ));
    assert!(matches!(
        dev.enable(9),
        Err(IrqError::LineOutOfRange { line: 9, count: 3 })
    ));
    assert!(matches!(
        dev.disable(7),
        Err(IrqError::LineOutOfRange { line: 7, count: 3 })
    ));
    h.join().unwrap();
    std::fs::remove_file(path).unwrap();
}

#[test]
fn a_malformed_line_table_is_refused() {
    let path = sock_path("badtable");
    let listener = EndpointListener::bind(&path).unwrap();
    let h = thread::spawn(move || {
        let c = listener.accept().unwrap();
        c.send_packet(&[0u8; 40]).unwrap();
        // Keep the connection open until the client has read the packet.
        thread::sleep(Duration::from_millis(200));
    });
    let err = IrqDevice::open(&path).unwrap_err();
    assert!(matches!(err, IrqError::BadLineTable { .. }), "{err}");
    h.join().unwrap();
    std::fs::remove_file(path).unwrap();
}

#[test]
fn opening_something_else_fails_clearly() {
    let missing = std::env::temp_dir().join("uvdar-irq-does-not-exist");
    assert!(matches!(
        IrqDevice::open(&missing),
        Err(IrqError::Open { .. })
    ));
    let file = std::env::temp_dir().join(format!("uvdar-irq-{}-plain", std::process::id()));
    std::fs::write(&file, b"x").unwrap();
    let err = IrqDevice::open(&file).unwrap_err();
    assert!(matches!(err, IrqError::NotADevice { .. }), "{err}");
    std::fs::remove_file(file).unwrap();
    assert!(
        uvdar_irq::endpoint::encode_line_table(&[("much-too-long-name", Trigger::Edge)]).is_err()
    );
}

#[test]
fn the_descriptor_drives_a_mio_poll() {
    use mio::unix::SourceFd;
    use mio::{Events, Interest, Poll, Token};
    use std::os::fd::AsRawFd;

    let (tx, rx) = std::sync::mpsc::channel::<()>();
    let (mut dev, h, path) = serve("mio", move |c| {
        c.send_line_table(LINES).unwrap();
        c.send_window_table(WINDOWS).unwrap();
        rx.recv().unwrap();
        c.send_event(&ev(1, 1, 42)).unwrap();
        rx.recv().unwrap();
    });
    let mut poll = Poll::new().unwrap();
    let fd = dev.as_raw_fd();
    poll.registry()
        .register(&mut SourceFd(&fd), Token(7), Interest::READABLE)
        .unwrap();
    let mut events = Events::with_capacity(4);
    // Nothing queued yet: a non-blocking read returns nothing and mio times out.
    let mut got = Vec::new();
    assert_eq!(dev.read_events(&mut got).unwrap(), 0);
    poll.poll(&mut events, Some(Duration::from_millis(50)))
        .unwrap();
    assert!(events.is_empty());
    tx.send(()).unwrap();
    poll.poll(&mut events, Some(Duration::from_secs(5)))
        .unwrap();
    assert_eq!(events.iter().next().map(|e| e.token()), Some(Token(7)));
    assert_eq!(dev.read_events(&mut got).unwrap(), 1);
    assert_eq!((got[0].line, got[0].timestamp_ns), (1, 42));
    tx.send(()).unwrap();
    h.join().unwrap();
    std::fs::remove_file(path).unwrap();
}
