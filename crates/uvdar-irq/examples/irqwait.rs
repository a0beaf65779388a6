// SPDX-License-Identifier: MIT OR Apache-2.0
//! Wait for interrupts on one named line through `IrqDevice`, checking what arrives.
//!
//! `irqwait DEVICE LINE COUNT TIMEOUT_MS` prints the line table, then waits for COUNT events of
//! LINE (re-arming a masked level line after each), and checks that their sequence numbers
//! have no gaps and their timestamps increase and are not in the future (CLOCK_MONOTONIC).
//! Exit 0 when all checks pass, 1 when one fails, 2 on bad arguments. Built statically for
//! armv7 it runs in the QEMU guests of kmod/test/run against the real module.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use nix::time::{clock_gettime, ClockId};
use uvdar_irq::IrqDevice;

fn now_ns() -> u64 {
    let ts = clock_gettime(ClockId::CLOCK_MONOTONIC).expect("CLOCK_MONOTONIC");
    u64::try_from(ts.tv_sec()).unwrap_or(0) * 1_000_000_000
        + u64::try_from(ts.tv_nsec()).unwrap_or(0)
}

fn run(dev_path: &str, line_name: &str, count: u64, timeout: Duration) -> Result<(), String> {
    let mut dev = IrqDevice::open(dev_path).map_err(|e| format!("open: {e}"))?;
    for l in dev.lines() {
        println!(
            "irqwait: line {} {:?} {:?} enabled={}",
            l.index, l.name, l.trigger, l.enabled
        );
    }
    let line = dev.line(line_name).map_err(|e| e.to_string())?.index;
    // A level line that fired while nobody listened is still masked: re-arm after opening.
    let rearmed = dev.rearm_masked().map_err(|e| format!("re-arm: {e}"))?;
    println!("irqwait: re-armed {rearmed} masked lines");
    println!("irqwait: READY waiting for {count} events on {line_name}");
    let deadline = Instant::now() + timeout;
    let (mut seen, mut prev_seq, mut prev_ts) = (0u64, None::<u32>, 0u64);
    while seen < count {
        let left = deadline.saturating_duration_since(Instant::now());
        let ev = dev
            .next_event(Some(left))
            .map_err(|e| format!("wait: {e}"))?
            .ok_or_else(|| format!("timeout after {seen} of {count} events"))?;
        if ev.line != line {
            continue;
        }
        let now = now_ns();
        if ev.timestamp_ns <= prev_ts || ev.timestamp_ns > now {
            return Err(format!(
                "timestamp {} not in ({prev_ts}, now={now}]",
                ev.timestamp_ns
            ));
        }
        if let Some(p) = prev_seq {
            if ev.seqno != p.wrapping_add(1) || ev.lost != 0 {
                return Err(format!("seqno {} after {p} (lost {})", ev.seqno, ev.lost));
            }
        }
        if ev.masked {
            dev.enable(line).map_err(|e| format!("re-arm: {e}"))?;
        }
        println!(
            "irqwait: event line={} seqno={} t={} latency_to_read_us={}",
            ev.line,
            ev.seqno,
            ev.timestamp_ns,
            (now - ev.timestamp_ns) / 1000
        );
        (prev_seq, prev_ts, seen) = (Some(ev.seqno), ev.timestamp_ns, seen + 1);
    }
    let c = dev.counters(line).map_err(|e| e.to_string())?;
    println!(
        "irqwait: counters interrupts={} masks={} dropped={}",
        c.interrupts, c.masks, c.dropped
    );
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    let parsed = match args.as_slice() {
        [_, dev, line, count, ms] => count
            .parse::<u64>()
            .ok()
            .zip(ms.parse::<u64>().ok())
            .map(|(c, m)| (dev, line, c, Duration::from_millis(m))),
        _ => None,
    };
    let Some((dev, line, count, timeout)) = parsed else {
        eprintln!("usage: irqwait DEVICE LINE COUNT TIMEOUT_MS");
        return ExitCode::from(2);
    };
    match run(dev, line, count, timeout) {
        Ok(()) => {
            println!("irqwait: ok {count} events on {line}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            println!("irqwait: FAIL {e}");
            ExitCode::from(1)
        }
    }
}
