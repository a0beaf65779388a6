// SPDX-License-Identifier: MIT OR Apache-2.0
//! `uvdar-hps dma asm|disasm|gen` at the process boundary: exact output, round trips, and
//! errors naming the line with exit code 3.

#[cfg(test)]
mod tests {
    use std::path::PathBuf;
    use std::process::{Command, Output};

    fn dma(args: &[&str]) -> Output {
        Command::new(env!("CARGO_BIN_EXE_uvdar-hps"))
            .arg("dma")
            .args(args)
            .output()
            .expect("run uvdar-hps")
    }

    fn stdout(o: &Output) -> String {
        String::from_utf8(o.stdout.clone()).unwrap()
    }
    fn stderr(o: &Output) -> String {
        String::from_utf8(o.stderr.clone()).unwrap()
    }

    fn file(dir: &tempfile::TempDir, name: &str, bytes: &[u8]) -> PathBuf {
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    }

    const LAB: &str = "\
; qemu-lab microcode: 4 KiB copy, event 0
    DMAMOV SAR, 0xfffc1000
    DMAMOV DAR, 0xfffc2000
    DMAMOV CCR, 0x007d41f5
    DMALP LC0, 64
body:
    DMALD
    DMAST
    DMALPEND LC0, body
    DMAWMB
    DMASEV 0
    DMAEND
";
    const LAB_HEX: &str = "bc000010fcffbc020020fcffbc01f5417d00203f04083802133400 00";

    #[test]
    fn asm_prints_lowercase_hex_and_writes_binary() {
        let dir = tempfile::tempdir().unwrap();
        let src = file(&dir, "lab.s", LAB.as_bytes());
        let bin = dir.path().join("lab.bin");
        let o = dma(&["asm", src.to_str().unwrap(), "-o", bin.to_str().unwrap()]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(stdout(&o), format!("{}\n", LAB_HEX.replace(' ', "")));
        assert_eq!(std::fs::read(&bin).unwrap().len(), 28);

        // disasm FILE.bin prints text that assembles back to the same bytes.
        let o = dma(&["disasm", bin.to_str().unwrap()]);
        assert!(o.status.success(), "{}", stderr(&o));
        let text = stdout(&o);
        assert!(text.contains("DMALPEND LC0, L0014"), "{text}");
        let again = file(&dir, "again.s", text.as_bytes());
        let o2 = dma(&["asm", again.to_str().unwrap()]);
        assert_eq!(stdout(&o2), stdout(&dma(&["asm", src.to_str().unwrap()])));
    }

    #[test]
    fn disasm_hex_matches_disasm_file() {
        let dir = tempfile::tempdir().unwrap();
        let bytes: Vec<u8> = (0..LAB_HEX.replace(' ', "").len() / 2)
            .map(|i| u8::from_str_radix(&LAB_HEX.replace(' ', "")[2 * i..2 * i + 2], 16).unwrap())
            .collect();
        let bin = file(&dir, "p.bin", &bytes);
        let a = dma(&["disasm", "--hex", LAB_HEX]);
        let b = dma(&["disasm", bin.to_str().unwrap()]);
        assert!(a.status.success(), "{}", stderr(&a));
        assert_eq!(stdout(&a), stdout(&b));
        assert!(stdout(&a).starts_with("    DMAMOV SAR, 0xfffc1000"));
    }

    #[test]
    fn bad_input_names_the_line_and_exits_3() {
        let dir = tempfile::tempdir().unwrap();
        let src = file(&dir, "bad.s", b"DMANOP\n\nDMAMOV XAR, 1\n");
        let o = dma(&["asm", src.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(3));
        let err = stderr(&o);
        assert!(err.contains("bad.s: line 3: bad operand \"XAR\""), "{err}");

        let o = dma(&["disasm", "--hex", "18ff"]);
        assert_eq!(o.status.code(), Some(3));
        assert!(
            stderr(&o).contains("at offset 0x1: undefined opcode 0xff"),
            "{}",
            stderr(&o)
        );
        let o = dma(&["disasm", "--hex", "1"]);
        assert_eq!(o.status.code(), Some(3));

        let o = dma(&["asm", dir.path().join("missing.s").to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1));
        let o = dma(&["disasm"]);
        assert_eq!(o.status.code(), Some(2));
    }

    #[test]
    fn gen_prints_a_frame_copy_that_assembles() {
        let dir = tempfile::tempdir().unwrap();
        let o = dma(&[
            "gen",
            "--src",
            "0xc0000000",
            "--dst",
            "0x30000000",
            "--len",
            "360960",
            "--event",
            "1",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let text = stdout(&o);
        assert!(text.contains("DMALP LC1, 11"), "{text}");
        assert!(text.contains("DMASEV 1"), "{text}");
        let s = file(&dir, "frame.s", text.as_bytes());
        assert!(dma(&["asm", s.to_str().unwrap()]).status.success());
        let o = dma(&[
            "gen", "--src", "0", "--dst", "0", "--len", "1", "--event", "40",
        ]);
        assert_eq!(o.status.code(), Some(2));
    }
}
