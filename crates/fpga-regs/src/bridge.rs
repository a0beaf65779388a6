// SPDX-License-Identifier: MIT OR Apache-2.0
//! Is an FPGA bridge enabled? Read from the fpga-bridge class in sysfs.
//!
//! Accessing a bridge window while the bridge is in reset does not fail cleanly (the access
//! hangs or reads garbage), so the daemon checks `/sys/class/fpga_bridge/br*/{name,state}` before
//! mapping (platform.md §A.5: names `hps2fpga`, `lwhps2fpga`, `fpga2hps`; `state` is
//! `enabled`/`disabled`). The class directory is a parameter so tests and the twin can point it
//! at a directory of their own.

use std::fs;
use std::path::Path;

use crate::mmio::MapError;

/// Name of the lightweight HPS-to-FPGA bridge in the fpga-bridge class.
pub const LW_BRIDGE_NAME: &str = "lwhps2fpga";
/// Name of the HPS-to-FPGA bridge.
pub const H2F_BRIDGE_NAME: &str = "hps2fpga";
/// The class directory on a running board.
pub const SYSFS_CLASS_DIR: &str = "/sys/class/fpga_bridge";

/// Check that bridge `name` is listed under `class_dir` with state `enabled`.
///
/// A missing class directory or bridge entry is not an error (`Ok(false)`): kernels without the
/// bridge drivers leave the bridges as the bootloader set them, which the design-ID check then
/// verifies. A bridge listed as disabled is [`MapError::BridgeDisabled`].
pub fn check_bridge(class_dir: &Path, name: &str) -> Result<bool, MapError> {
    let Ok(entries) = fs::read_dir(class_dir) else {
        return Ok(false);
    };
    for entry in entries.flatten() {
        let dir = entry.path();
        let Ok(found) = fs::read_to_string(dir.join("name")) else {
            continue;
        };
        if found.trim() != name {
            continue;
        }
        let state_path = dir.join("state");
        let state = fs::read_to_string(&state_path).map_err(|source| MapError::Open {
            path: state_path.clone(),
            source,
        })?;
        return match state.trim() {
            "enabled" => Ok(true),
            other => Err(MapError::BridgeDisabled {
                bridge: name.to_owned(),
                state: other.to_owned(),
                path: state_path,
            }),
        };
    }
    Ok(false)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn class_dir(tag: &str, bridges: &[(&str, &str)]) -> PathBuf {
        let root = std::env::temp_dir().join(format!("fpga-regs-br-{}-{tag}", std::process::id()));
        let _ = fs::remove_dir_all(&root);
        for (i, (name, state)) in bridges.iter().enumerate() {
            let d = root.join(format!("br{i}"));
            fs::create_dir_all(&d).unwrap();
            fs::write(d.join("name"), format!("{name}\n")).unwrap();
            fs::write(d.join("state"), format!("{state}\n")).unwrap();
        }
        fs::create_dir_all(&root).unwrap();
        root
    }

    #[test]
    fn enabled_disabled_and_missing_bridges() {
        let root = class_dir(
            "a",
            &[
                ("hps2fpga", "disabled"),
                ("lwhps2fpga", "enabled"),
                ("fpga2hps", "disabled"),
            ],
        );
        assert!(check_bridge(&root, LW_BRIDGE_NAME).unwrap());
        let e = check_bridge(&root, H2F_BRIDGE_NAME).unwrap_err();
        assert!(matches!(&e, MapError::BridgeDisabled { bridge, state, .. }
            if bridge == "hps2fpga" && state == "disabled"));
        assert!(e.to_string().contains("hps2fpga"), "{e}");
        assert!(!check_bridge(&root, "fpga2sdram").unwrap());
        assert!(!check_bridge(&root.join("absent"), LW_BRIDGE_NAME).unwrap());
        fs::remove_dir_all(&root).unwrap();
    }
}
