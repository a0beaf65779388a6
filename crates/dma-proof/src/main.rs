// SPDX-License-Identifier: MIT OR Apache-2.0
//! `dma-proof`: run the differential case list.
//!
//! ```text
//! dma-proof [--target model|qemu|board] [--platform zynq-qemu|cyclone5] [--mem PATH]
//!           [--irq PATH] [--dmac PHYS] [--arena PHYS] [--bad-addr PHYS] [--filter TEXT] [--list]
//! ```
//! `--target model` runs the model against a second model (a smoke test of the harness on
//! any host). `qemu`/`board` map the DMAC and the arena from `--mem` (default
//! `/dev/uvdar-irq`, the module's windows; `/dev/mem` also works) and read interrupts from
//! `--irq`. Prints `ok:`/`FAIL:` per case and ends with `N passed, M failed`; exit 1 if any
//! failed, 2 on bad arguments or when the target cannot be opened.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use dma330::interp::Config;
use dma_proof::cases::{Layout, ARENA_LEN};
use dma_proof::hw::HwTarget;
use dma_proof::model::ModelTarget;
use dma_proof::run::check;
use dma_proof::target::Target;

struct Args {
    target: String,
    platform: String,
    mem: PathBuf,
    irq: PathBuf,
    dmac: u32,
    arena: u32,
    bad_addr: u32,
    filter: String,
    list: bool,
}

fn number(s: &str) -> Result<u32, String> {
    let r = match s.strip_prefix("0x") {
        Some(h) => u32::from_str_radix(h, 16),
        None => s.parse(),
    };
    r.map_err(|_| format!("not a number: {s}"))
}

fn parse() -> Result<Args, String> {
    let mut a = Args {
        target: "model".into(),
        platform: "zynq-qemu".into(),
        mem: "/dev/uvdar-irq".into(),
        irq: "/dev/uvdar-irq".into(),
        dmac: 0xf800_3000,
        arena: 0x1c40_0000,
        bad_addr: 0x6000_0000,
        filter: String::new(),
        list: false,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        if flag == "--list" {
            a.list = true;
            continue;
        }
        let v = it.next().ok_or(format!("{flag} needs a value"))?;
        match flag.as_str() {
            "--target" => a.target = v,
            "--platform" => a.platform = v,
            "--mem" => a.mem = v.into(),
            "--irq" => a.irq = v.into(),
            "--dmac" => a.dmac = number(&v)?,
            "--arena" => a.arena = number(&v)?,
            "--bad-addr" => a.bad_addr = number(&v)?,
            "--filter" => a.filter = v,
            _ => return Err(format!("unknown option {flag}")),
        }
    }
    Ok(a)
}

fn run_all<T: Target>(target: &mut T, a: &Args, layout: &Layout) -> Result<bool, String> {
    let cases = dma_proof::all_cases(layout).map_err(|e| error_report::chain(&e))?;
    let mut model = ModelTarget::new(layout.cfg, layout.base, ARENA_LEN);
    let (mut pass, mut fail) = (0, 0);
    let start = Instant::now();
    for case in cases.iter().filter(|c| c.name.contains(&a.filter)) {
        if a.list {
            println!("{}", case.name);
            continue;
        }
        let t = Instant::now();
        let v = check(&mut model, target, case);
        let ms = t.elapsed().as_secs_f64() * 1e3;
        match v.result {
            Ok(note) => {
                pass += 1;
                println!("ok: {} [{ms:.1} ms]: {note}", v.name);
            }
            Err(why) => {
                fail += 1;
                println!("FAIL: {}: {why}", v.name);
            }
        }
    }
    println!(
        "figure: dma-proof {} cases on {} in {:.2} s",
        pass + fail,
        target.label(),
        start.elapsed().as_secs_f64()
    );
    println!("dma-proof: {pass} passed, {fail} failed");
    Ok(fail == 0)
}

fn main() -> ExitCode {
    let a = match parse() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("dma-proof: {e}");
            return ExitCode::from(2);
        }
    };
    let cfg = match a.platform.as_str() {
        "zynq-qemu" => Config::zynq_qemu(),
        "cyclone5" => Config::cyclone_v(),
        other => {
            eprintln!("dma-proof: unknown platform {other}");
            return ExitCode::from(2);
        }
    };
    let layout = Layout {
        base: a.arena,
        bad_addr: a.bad_addr,
        cfg,
    };
    let result = match a.target.as_str() {
        "model" => run_all(&mut ModelTarget::new(cfg, a.arena, ARENA_LEN), &a, &layout),
        "qemu" | "board" => {
            let label = if a.target == "qemu" { "qemu" } else { "board" };
            match HwTarget::open(label, &a.mem, a.dmac, a.arena, ARENA_LEN, &a.irq) {
                Ok(mut t) => {
                    println!("dma-proof: abort line present: {}", t.has_abort_line());
                    run_all(&mut t, &a, &layout)
                }
                Err(e) => Err(error_report::chain(&e)),
            }
        }
        other => Err(format!("unknown target {other}")),
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("dma-proof: {e}");
            ExitCode::from(2)
        }
    }
}
