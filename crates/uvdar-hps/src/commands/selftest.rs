// SPDX-License-Identifier: MIT OR Apache-2.0
//! `uvdar-hps selftest [--platform cyclone5|zynq-qemu|virt-qemu] [--json]`: bring-up checks
//! of the HPS side (design ID, bridges, every interrupt line, DMA-330 loopback, u-dma-buf sync,
//! camera chip ID). The hardware checks are `dma_proof::selftest` (the loopback starts the DMAC on
//! raw addresses); the camera's chip ID is read here with the daemon's own camera driver
//! (`I2C_RDWR`, the MT9V034's repeated-start register read). This module runs them, prints and
//! sets the exit status.
//!
//! Output: one `PASS|FAIL|SKIP <check>: <detail>` line per check, then
//! `selftest: N passed, M failed, K skipped`. `--json` prints one JSON object instead:
//! `{"platform":..,"checks":[{"name":..,"status":"pass|fail|skip","detail":..}],"passed":N,
//! "failed":M,"skipped":K}`. Exit 0 when nothing failed, 5 when a check failed. Run it with
//! the daemon stopped.

use clap::{Args, ValueEnum};
use dma_proof::selftest::{self, Paths, Platform, Status};

use crate::camera::i2cdev::I2cDev;
use crate::camera::Mt9v034;
use crate::error::{CliError, CliResult};

/// Platforms the self-test knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PlatformArg {
    /// The DE10-Nano (Cyclone V SoC).
    Cyclone5,
    /// QEMU -M xilinx-zynq-a9 with tests/qemu's device tree.
    ZynqQemu,
    /// QEMU -M virt with dts/qemu's uvdar-irq node.
    VirtQemu,
}

/// Arguments of `selftest`.
#[derive(Debug, Args)]
pub struct SelftestArgs {
    /// Which machine this is (decides addresses and which checks apply).
    #[arg(long, value_enum, default_value = "cyclone5")]
    pub platform: PlatformArg,
    /// Print one JSON object instead of the PASS/FAIL lines.
    #[arg(long)]
    pub json: bool,
}

fn platform(p: PlatformArg) -> Platform {
    match p {
        PlatformArg::Cyclone5 => Platform::Cyclone5,
        PlatformArg::ZynqQemu => Platform::ZynqQemu,
        PlatformArg::VirtQemu => Platform::VirtQemu,
    }
}

fn count(checks: &[selftest::Check], s: Status) -> usize {
    checks.iter().filter(|c| c.status == s).count()
}

/// Render the results; `(text, failed)`.
pub fn render(p: Platform, checks: &[selftest::Check], json: bool) -> (String, usize) {
    let (pass, fail, skip) = (
        count(checks, Status::Pass),
        count(checks, Status::Fail),
        count(checks, Status::Skip),
    );
    let text = if json {
        let list: Vec<serde_json::Value> = checks
            .iter()
            .map(|c| {
                serde_json::json!({
                    "name": c.name,
                    "status": c.status.word().to_lowercase(),
                    "detail": c.detail,
                })
            })
            .collect();
        serde_json::json!({
            "platform": p.name(),
            "checks": list,
            "passed": pass,
            "failed": fail,
            "skipped": skip,
        })
        .to_string()
    } else {
        let mut lines: Vec<String> = checks.iter().map(selftest::Check::line).collect();
        lines.push(format!(
            "selftest: {pass} passed, {fail} failed, {skip} skipped"
        ));
        lines.join("\n")
    };
    (text, fail)
}

/// The camera's chip ID over I²C, with the daemon's driver (`camera-i2c-id`).
fn camera_check(p: Platform, paths: &Paths) -> selftest::Check {
    const NAME: &str = "camera-i2c-id";
    if !p.has_fpga() {
        return selftest::Check::new(NAME, Status::Skip, "no camera in QEMU");
    }
    let result = u8::try_from(paths.i2c_addr)
        .map_err(|_| format!("i2c address {:#x} is not 7-bit", paths.i2c_addr))
        .and_then(|addr| {
            let bus = I2cDev::open(&paths.i2c).map_err(|e| crate::error::chain(&e))?;
            let id = Mt9v034::new(Box::new(bus), addr)
                .check_chip()
                .map_err(|e| crate::error::chain(&e))?;
            Ok(format!("chip id {id:#06x} (mt9v034) at {addr:#04x}"))
        });
    selftest::Check::from_result(NAME, result)
}

/// Run the self-test.
pub fn run(args: SelftestArgs) -> CliResult {
    let p = platform(args.platform);
    let paths = Paths::default();
    let mut checks = selftest::run_all(p, &paths);
    checks.push(camera_check(p, &paths));
    let (text, failed) = render(p, &checks, args.json);
    println!("{text}");
    if failed > 0 {
        return Err(CliError::check_failed(format!(
            "selftest: {failed} of {} checks failed on {}",
            checks.len(),
            p.name()
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use dma_proof::selftest::Check;

    fn sample() -> Vec<Check> {
        vec![
            Check {
                name: "bridges".into(),
                status: Status::Skip,
                detail: "no FPGA bridges in QEMU".into(),
            },
            Check {
                name: "irq-dma0".into(),
                status: Status::Pass,
                detail: "INTID 46".into(),
            },
            Check {
                name: "dma-loopback".into(),
                status: Status::Fail,
                detail: "checksum 0x1".into(),
            },
        ]
    }

    #[test]
    fn text_has_one_line_per_check_and_a_summary() {
        let (t, failed) = render(Platform::ZynqQemu, &sample(), false);
        assert_eq!(failed, 1);
        assert_eq!(
            t,
            "SKIP bridges: no FPGA bridges in QEMU\nPASS irq-dma0: INTID 46\n\
             FAIL dma-loopback: checksum 0x1\nselftest: 1 passed, 1 failed, 1 skipped"
        );
    }

    #[test]
    fn json_carries_the_same_checks() {
        let (t, _) = render(Platform::ZynqQemu, &sample(), true);
        let v: serde_json::Value = serde_json::from_str(&t).unwrap();
        assert_eq!(v["platform"], "zynq-qemu");
        assert_eq!(v["checks"][1]["status"], "pass");
        assert_eq!(v["checks"][2]["name"], "dma-loopback");
        assert_eq!(
            (v["passed"].as_u64(), v["failed"].as_u64()),
            (Some(1), Some(1))
        );
    }
}
