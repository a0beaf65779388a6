// SPDX-License-Identifier: MIT OR Apache-2.0
//! `camera exposure|aec|flip` against the in-process twin's MT9V034 model: round trips checked
//! in the sensor's registers, refused values changing nothing, the chip-version check at
//! start-up, and the CLI's exit codes.
#![cfg(feature = "twin")]

mod common;

#[cfg(test)]
mod tests {
    use std::process::Command;

    use serde_json::{json, Value};
    use uvdar_hps::config::Config;
    use uvdar_hps::control::ErrorCode;
    use uvdar_hps::runner::{self, Setup, Target};
    use uvdar_hps::twin_env::TwinEnv;

    use crate::common::code;
    use crate::common::{binary, Harness};

    /// (exposure 0x0B, read mode 0x0D, AEC/AGC 0xAF, writes) in the twin's sensor.
    fn regs(h: &Harness) -> (u16, u16, u16, u64) {
        let s = h.twin.handle.sensor().sensor();
        (s.reg(0x0B), s.reg(0x0D), s.reg(0xAF), s.writes())
    }

    #[test]
    fn exposure_aec_and_flip_round_trip_through_the_sensor_registers() {
        let h = Harness::start(Config::default());
        let get = h.call("camera.exposure", json!({})).unwrap();
        assert_eq!(
            get,
            json!({"chip_version": "0x1324", "exposure_rows": 480, "aec": true, "flip": "none"})
        );
        let r = h.call("camera.exposure", json!({"rows": 1000})).unwrap();
        assert_eq!(r["exposure_rows"], 1000);
        assert_eq!(regs(&h).0, 1000);
        assert_eq!(
            h.call("camera.exposure", Value::Null).unwrap()["exposure_rows"],
            1000
        );
        let r = h.call("camera.aec", json!({"on": false})).unwrap();
        assert_eq!(r["aec"], false);
        assert_eq!(regs(&h).2, 0x0002, "agc bit kept");
        assert_eq!(
            h.call("camera.aec", json!({"on": true})).unwrap()["aec"],
            true
        );
        assert_eq!(regs(&h).2, 0x0003);
        for (mode, reg) in [
            ("hv", 0x0330),
            ("h", 0x0320),
            ("v", 0x0310),
            ("none", 0x0300),
        ] {
            let r = h.call("camera.flip", json!({"mode": mode})).unwrap();
            assert_eq!(r["flip"], mode);
            assert_eq!(regs(&h).1, reg, "{mode}");
        }
        assert_eq!(h.call("camera.get", Value::Null).unwrap()["flip"], "none");
    }

    #[test]
    fn status_reports_the_camera() {
        let h = Harness::start(Config::default());
        let c = &h.status()["camera"];
        assert_eq!(
            *c,
            json!({"connected": true, "chip_id": "0x1324", "exposure_rows": 480, "aec": true,
                   "flip": "none", "last_i2c_error": null})
        );
        h.call("camera.exposure", json!({"rows": 700})).unwrap();
        h.call("camera.flip", json!({"mode": "hv"})).unwrap();
        // Read again at most once per second.
        std::thread::sleep(uvdar_hps::daemon::camera::STATUS_REFRESH);
        let s = h.status();
        assert_eq!(s["camera"]["exposure_rows"], 700, "{s}");
        assert_eq!(s["camera"]["flip"], "hv", "{s}");
        // Existing keys are unchanged beside the new ones.
        assert_eq!(s["dma_timeouts"], 0);
        assert_eq!(s["dev_mem"], json!([]), "no /dev/mem by default");
    }

    #[test]
    fn bad_values_are_refused_and_change_nothing() {
        let h = Harness::start(Config::default());
        h.call("camera.exposure", json!({"rows": 700})).unwrap();
        let before = regs(&h);
        for (cmd, bad) in [
            ("camera.exposure", json!({"rows": 0})),
            ("camera.exposure", json!({"rows": 32766})),
            ("camera.exposure", json!({"rows": -5})),
            ("camera.exposure", json!({"rows": "x"})),
            ("camera.exposure", json!({"rows": 10, "bogus": 1})),
            ("camera.aec", json!({"on": "yes"})),
            ("camera.flip", json!({"mode": "diagonal"})),
            ("camera.flip", json!({"mode": 3})),
        ] {
            let e = h.call(cmd, bad.clone()).unwrap_err();
            assert_eq!(code(e), ErrorCode::InvalidArgument, "{cmd} {bad}");
        }
        assert_eq!(
            code(h.call("camera.zoom", Value::Null).unwrap_err()),
            ErrorCode::UnknownCommand
        );
        assert_eq!(regs(&h), before, "no register written");
    }

    #[test]
    fn the_cli_sets_and_prints_and_refuses_bad_values_with_exit_2() {
        let h = Harness::start(Config::default());
        let sock = h.socket.display().to_string();
        let cli = |args: &[&str]| {
            Command::new(binary())
                .args(args)
                .args(["--control-socket", &sock])
                .output()
                .unwrap()
        };
        let o = cli(&["camera", "exposure", "321"]);
        assert!(o.status.success(), "{o:?}");
        let v: Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["exposure_rows"], 321);
        let o = cli(&["camera", "flip", "v"]);
        assert!(o.status.success(), "{o:?}");
        let o = cli(&["camera", "aec", "off"]);
        assert!(o.status.success(), "{o:?}");
        let v: Value = serde_json::from_slice(&cli(&["camera", "flip"]).stdout).unwrap();
        assert_eq!(
            (v["flip"].as_str(), v["aec"].as_bool()),
            (Some("v"), Some(false))
        );
        let before = regs(&h);
        for bad in [
            &["camera", "exposure", "0"][..],
            &["camera", "exposure", "40000"],
            &["camera", "flip", "diagonal"],
            &["camera", "aec", "maybe"],
        ] {
            let o = cli(bad);
            assert_eq!(o.status.code(), Some(2), "{bad:?}: {o:?}");
        }
        assert_eq!(regs(&h), before);
    }

    #[test]
    fn the_camera_address_must_be_7_bit() {
        let e = Config::parse("[camera]\naddress = 0x90\n", std::path::Path::new("c.toml"))
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "c.toml: camera.address = 144: must be a 7-bit i2c address (0x00-0x7f)"
        );
        let c = Config::parse(
            "[camera]\naddress = 0x4c\nrequired = true\n",
            "c.toml".as_ref(),
        )
        .unwrap();
        assert_eq!((c.camera.address, c.camera.required), (0x4C, true));
    }

    fn prepare_on(env: &TwinEnv, required: bool) -> Result<runner::Prepared, String> {
        let mut config = Config::default();
        config.camera.required = required;
        let dir = env.devroot.parent().unwrap().to_owned();
        config.recording.directory = dir.join("rec");
        let setup = Setup {
            config,
            config_path: None,
            socket: dir.join(format!("control-{required}.sock")),
            signals: false,
            observer: None,
        };
        runner::prepare(setup, Target::Devroot(env.devroot.clone())).map_err(|e| e.to_string())
    }

    #[test]
    fn a_wrong_chip_version_is_refused_when_required_and_reported_otherwise() {
        let dir = tempfile::tempdir().unwrap();
        let env = TwinEnv::start(3, true, Some(&dir.path().join("devroot"))).unwrap();
        env.handle.sensor().poke(0x00, 0x1313); // an MT9V032
        let e = prepare_on(&env, true).unwrap_err();
        assert!(
            e.contains("start-up refused: camera chip version 0x1313 is not the mt9v034's 0x1324"),
            "{e}"
        );
        // Not required: the daemon starts and the camera commands say why they cannot work.
        let prepared = prepare_on(&env, false).unwrap();
        let socket = dir.path().join("control-false.sock");
        let stop = prepared.daemon.stop_handle();
        let thread = std::thread::spawn(move || prepared.daemon.run());
        let call = |cmd: &str, a: Value| {
            uvdar_hps::control::Client::connect(&socket, std::time::Duration::from_secs(10))
                .unwrap()
                .call(cmd, a)
        };
        let e = call("camera.exposure", json!({"rows": 100})).unwrap_err();
        assert!(e.to_string().contains("0x1313"), "{e}");
        let st = call("status", Value::Null).unwrap();
        assert_eq!(st["camera"]["connected"], false, "{st}");
        assert_eq!(st["camera"]["chip_id"], Value::Null, "{st}");
        assert!(
            st["camera"]["last_i2c_error"]
                .as_str()
                .is_some_and(|e| e.contains("0x1313")),
            "{st}"
        );
        assert_eq!(code(e), ErrorCode::Unavailable);
        assert_eq!(
            env.handle.sensor().sensor().reg(0x0B),
            480,
            "nothing written"
        );
        // The right sensor appears: the next request reconnects.
        env.handle.sensor().poke(0x00, 0x1324);
        let r = call("camera.exposure", json!({"rows": 100})).unwrap();
        assert_eq!(r["exposure_rows"], 100);
        stop.stop();
        thread.join().unwrap().unwrap();
    }
}
