// SPDX-License-Identifier: MIT OR Apache-2.0
//! `uvdar-hps detect` at the process boundary: byte-exact output on every shared FAST vector,
//! and clear errors with the documented exit codes on bad input.
//!
//! Vectors are found at `$UVDAR_VECTORS/fast` or the repository's copy (`crates/test-vectors/data/fast`).

#[cfg(test)]
mod tests {
    use std::path::{Path, PathBuf};
    use std::process::{Command, Output};

    fn vectors_dir() -> PathBuf {
        test_vectors::dir("fast")
    }

    fn detect(args: &[&Path]) -> Output {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_uvdar-hps"));
        cmd.arg("detect");
        for (k, a) in args.iter().enumerate() {
            if k == 1 {
                cmd.arg("--config");
            }
            cmd.arg(a);
        }
        cmd.output().expect("run uvdar-hps")
    }

    /// A scratch directory removed on drop (no extra dev-dependency).
    struct Scratch(PathBuf);
    impl Scratch {
        fn new(tag: &str) -> Self {
            let p = std::env::temp_dir().join(format!("detect-cli-{}-{tag}", std::process::id()));
            let _ = std::fs::remove_dir_all(&p);
            std::fs::create_dir_all(&p).unwrap();
            Scratch(p)
        }
        fn file(&self, name: &str, bytes: &[u8]) -> PathBuf {
            let p = self.0.join(name);
            std::fs::write(&p, bytes).unwrap();
            p
        }
    }
    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    fn stderr(o: &Output) -> String {
        String::from_utf8_lossy(&o.stderr).into_owned()
    }

    #[test]
    fn output_equals_expected_json_for_every_vector() {
        let dirs = test_vectors::fast_frames();
        for dir in dirs {
            let out = detect(&[&dir.join("image.png"), &dir.join("config.json")]);
            assert!(out.status.success(), "{}: {}", dir.display(), stderr(&out));
            let expected = std::fs::read_to_string(dir.join("expected.json")).unwrap();
            let got = String::from_utf8(out.stdout).unwrap();
            assert_eq!(got.trim_end(), expected.trim_end(), "{}", dir.display());
        }
    }

    #[test]
    fn default_config_needs_no_file() {
        let dir = vectors_dir().join("f01_basic");
        let out = detect(&[&dir.join("image.png")]);
        assert!(out.status.success(), "{}", stderr(&out));
        let expected = std::fs::read_to_string(dir.join("expected.json")).unwrap();
        assert_eq!(
            String::from_utf8(out.stdout).unwrap().trim_end(),
            expected.trim_end()
        );
    }

    #[test]
    fn bad_images_exit_3_and_missing_files_exit_1() {
        let s = Scratch::new("img");
        let rgb = s.0.join("rgb.png");
        image::RgbImage::new(752, 480).save(&rgb).unwrap();
        let small = s.0.join("small.png");
        image::GrayImage::new(640, 480).save(&small).unwrap();
        let grey16 = s.0.join("grey16.png");
        image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::new(752, 480)
            .save(&grey16)
            .unwrap();
        let garbage = s.file("garbage.png", b"this is not a png");
        let cases: [(&Path, i32, &str); 5] = [
            (&rgb, 3, "not 8-bit greyscale"),
            (&grey16, 3, "not 8-bit greyscale"),
            (&small, 3, "640x480, expected 752x480"),
            (&garbage, 3, "not a readable PNG"),
            (&s.0.join("absent.png"), 1, "cannot read"),
        ];
        for (path, code, msg) in cases {
            let out = detect(&[path]);
            assert_eq!(
                out.status.code(),
                Some(code),
                "{}: {}",
                path.display(),
                stderr(&out)
            );
            assert!(
                stderr(&out).contains(msg),
                "{}: {}",
                path.display(),
                stderr(&out)
            );
            assert!(out.stdout.is_empty());
        }
    }

    #[test]
    fn bad_configs_are_reported() {
        let s = Scratch::new("cfg");
        let image = vectors_dir().join("f01_basic/image.png");
        let cases: [(&str, i32, &str); 5] = [
            (
                r#"{"threshold": 300}"#,
                3,
                "threshold = 300 is outside 0..=255",
            ),
            (r#"{"threshold_sun": -1}"#, 3, "threshold_sun = -1"),
            (r#"{"thresh": 50}"#, 3, "unknown field"),
            ("{", 3, "bad detector configuration"),
            (r#"{"mask": "no-such-mask.png"}"#, 1, "no-such-mask.png"),
        ];
        for (k, (json, code, msg)) in cases.into_iter().enumerate() {
            let cfg = s.file(&format!("c{k}.json"), json.as_bytes());
            let out = detect(&[&image, &cfg]);
            assert_eq!(out.status.code(), Some(code), "{json}: {}", stderr(&out));
            assert!(stderr(&out).contains(msg), "{json}: {}", stderr(&out));
        }
        let out = detect(&[&image, &s.0.join("absent.json")]);
        assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    }
}
