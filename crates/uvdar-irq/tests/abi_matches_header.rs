// SPDX-License-Identifier: MIT OR Apache-2.0
//! Compiles the real uapi header with the host C compiler and compares every size, offset and
//! ioctl number with the Rust mirror, so the two cannot drift apart.
// An integration test is its own crate: its #[test]s are the module under test.
#![allow(clippy::tests_outside_test_module)]

use std::collections::HashMap;
use std::mem::{offset_of, size_of};
use std::path::PathBuf;
use std::process::Command;

use uvdar_irq::abi::*;

const PROBE: &str = r#"
#include <stddef.h>
#include <stdio.h>
#include "uvdar_irq.h"
#define P(name, val) printf("%s %llu\n", name, (unsigned long long)(val))
#define S(t) P("sizeof " #t, sizeof(struct t))
#define O(t, f) P(#t "." #f, offsetof(struct t, f))
int main(void)
{
	S(uvdar_irq_event); O(uvdar_irq_event, flags); O(uvdar_irq_event, seqno);
	O(uvdar_irq_event, padding); O(uvdar_irq_event, timestamp_ns);
	S(uvdar_irq_line_info); O(uvdar_irq_line_info, trigger); O(uvdar_irq_line_info, enabled);
	O(uvdar_irq_line_info, masked); O(uvdar_irq_line_info, name);
	S(uvdar_irq_device_info); O(uvdar_irq_device_info, queue_len);
	S(uvdar_irq_counters); O(uvdar_irq_counters, interrupts); O(uvdar_irq_counters, masks);
	O(uvdar_irq_counters, dropped);
	S(uvdar_irq_window_info); O(uvdar_irq_window_info, phys); O(uvdar_irq_window_info, size);
	O(uvdar_irq_window_info, mmap_offset); O(uvdar_irq_window_info, name);
	P("UVDAR_IRQ_MAX_LINES", UVDAR_IRQ_MAX_LINES); P("UVDAR_IRQ_MAX_WINDOWS", UVDAR_IRQ_MAX_WINDOWS);
	P("UVDAR_IRQ_NAME_LEN", UVDAR_IRQ_NAME_LEN);
	P("UVDAR_IRQ_EVENT_OVERFLOW", UVDAR_IRQ_EVENT_OVERFLOW);
	P("UVDAR_IRQ_EVENT_MASKED", UVDAR_IRQ_EVENT_MASKED);
	P("UVDAR_IRQ_TRIGGER_EDGE", UVDAR_IRQ_TRIGGER_EDGE);
	P("UVDAR_IRQ_TRIGGER_LEVEL", UVDAR_IRQ_TRIGGER_LEVEL);
	P("UVDAR_IRQ_IOC_MAGIC", UVDAR_IRQ_IOC_MAGIC);
	P("UVDAR_IRQ_IOC_DEVICE_INFO", UVDAR_IRQ_IOC_DEVICE_INFO);
	P("UVDAR_IRQ_IOC_LINE_INFO", UVDAR_IRQ_IOC_LINE_INFO);
	P("UVDAR_IRQ_IOC_ENABLE", UVDAR_IRQ_IOC_ENABLE);
	P("UVDAR_IRQ_IOC_DISABLE", UVDAR_IRQ_IOC_DISABLE);
	P("UVDAR_IRQ_IOC_COUNTERS", UVDAR_IRQ_IOC_COUNTERS);
	P("UVDAR_IRQ_IOC_WINDOW_INFO", UVDAR_IRQ_IOC_WINDOW_INFO);
	return 0;
}
"#;

fn header_values() -> HashMap<String, u64> {
    let manifest = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let uapi = manifest.join("../../kmod/include/uapi");
    let dir = std::env::temp_dir().join(format!("uvdar-irq-abi-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let src = dir.join("probe.c");
    let exe = dir.join("probe");
    std::fs::write(&src, PROBE).unwrap();
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let status = Command::new(&cc)
        .arg("-Wall")
        .arg("-Werror")
        .arg("-I")
        .arg(&uapi)
        .arg("-o")
        .arg(&exe)
        .arg(&src)
        .status()
        .unwrap_or_else(|e| panic!("cannot run the C compiler {cc:?}: {e}"));
    assert!(
        status.success(),
        "the uapi header does not compile with {cc}"
    );
    let out = Command::new(&exe).output().unwrap();
    std::fs::remove_dir_all(&dir).ok();
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            let (k, v) = l.rsplit_once(' ').unwrap();
            (k.to_owned(), v.parse().unwrap())
        })
        .collect()
}

#[test]
fn sizes_offsets_constants_and_ioctl_numbers_match_the_c_header() {
    let h = header_values();
    let expect = |k: &str, v: usize| assert_eq!(h[k], v as u64, "{k}");
    expect("sizeof uvdar_irq_event", size_of::<RawEvent>());
    expect("uvdar_irq_event.flags", offset_of!(RawEvent, flags));
    expect("uvdar_irq_event.seqno", offset_of!(RawEvent, seqno));
    expect("uvdar_irq_event.padding", offset_of!(RawEvent, padding));
    expect(
        "uvdar_irq_event.timestamp_ns",
        offset_of!(RawEvent, timestamp_ns),
    );
    expect("sizeof uvdar_irq_line_info", size_of::<RawLineInfo>());
    expect(
        "uvdar_irq_line_info.trigger",
        offset_of!(RawLineInfo, trigger),
    );
    expect(
        "uvdar_irq_line_info.enabled",
        offset_of!(RawLineInfo, enabled),
    );
    expect(
        "uvdar_irq_line_info.masked",
        offset_of!(RawLineInfo, masked),
    );
    expect("uvdar_irq_line_info.name", offset_of!(RawLineInfo, name));
    expect("sizeof uvdar_irq_device_info", size_of::<RawDeviceInfo>());
    expect(
        "uvdar_irq_device_info.queue_len",
        offset_of!(RawDeviceInfo, queue_len),
    );
    expect("sizeof uvdar_irq_counters", size_of::<RawCounters>());
    expect(
        "uvdar_irq_counters.interrupts",
        offset_of!(RawCounters, interrupts),
    );
    expect("uvdar_irq_counters.masks", offset_of!(RawCounters, masks));
    expect(
        "uvdar_irq_counters.dropped",
        offset_of!(RawCounters, dropped),
    );
    expect("sizeof uvdar_irq_window_info", size_of::<RawWindowInfo>());
    expect(
        "uvdar_irq_window_info.phys",
        offset_of!(RawWindowInfo, phys),
    );
    expect(
        "uvdar_irq_window_info.size",
        offset_of!(RawWindowInfo, size),
    );
    expect(
        "uvdar_irq_window_info.mmap_offset",
        offset_of!(RawWindowInfo, mmap_offset),
    );
    expect(
        "uvdar_irq_window_info.name",
        offset_of!(RawWindowInfo, name),
    );
    expect("UVDAR_IRQ_MAX_LINES", MAX_LINES);
    expect("UVDAR_IRQ_MAX_WINDOWS", MAX_WINDOWS);
    expect("UVDAR_IRQ_NAME_LEN", NAME_LEN);
    expect("UVDAR_IRQ_EVENT_OVERFLOW", EVENT_OVERFLOW as usize);
    expect("UVDAR_IRQ_EVENT_MASKED", EVENT_MASKED as usize);
    expect("UVDAR_IRQ_TRIGGER_EDGE", TRIGGER_EDGE as usize);
    expect("UVDAR_IRQ_TRIGGER_LEVEL", TRIGGER_LEVEL as usize);
    expect("UVDAR_IRQ_IOC_MAGIC", IOC_MAGIC as usize);
    for (name, code) in uvdar_irq::sys::request_codes() {
        assert_eq!(h[name], code, "{name}");
    }
}
