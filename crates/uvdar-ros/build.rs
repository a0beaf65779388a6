// SPDX-License-Identifier: MIT OR Apache-2.0
//! Generates the Rust message types from the repository's `.msg` files (`ros/msg/`).
//!
//! `ros/msg/*.msg` belong to the package `uvdar_core`; `ros/msg/<pkg>/*.msg` to `<pkg>`. For each
//! message the generator computes what a ROS 1 subscriber checks: the md5sum (genmsg's rule: the
//! definition without comments, constants first, a nested message's type replaced by its md5sum)
//! and the full definition text carried in the TCPROS connection header (the message's text, then
//! for each nested type a line of 80 `=`, `MSG: pkg/Type` and its text).

use md5::{Digest, Md5};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The primitive types of the ROS 1 message language and their Rust types.
const PRIMITIVES: &[(&str, &str)] = &[
    ("bool", "u8"),
    ("int8", "i8"),
    ("uint8", "u8"),
    ("byte", "u8"),
    ("char", "u8"),
    ("int16", "i16"),
    ("uint16", "u16"),
    ("int32", "i32"),
    ("uint32", "u32"),
    ("int64", "i64"),
    ("uint64", "u64"),
    ("float32", "f32"),
    ("float64", "f64"),
    ("string", "String"),
    ("time", "crate::msg::RosTime"),
    ("duration", "crate::msg::RosDuration"),
];

struct Field {
    /// The type as written (`uint8[]`, `Point2DWithFloat[]`).
    written: String,
    /// Fully qualified base type for messages (`uvdar_core/Point2DWithFloat`), or the primitive.
    base: String,
    array: bool,
    name: String,
}

struct Msg {
    package: String,
    name: String,
    text: String,
    constants: Vec<String>,
    fields: Vec<Field>,
    file: PathBuf,
}

fn primitive(t: &str) -> Option<&'static str> {
    PRIMITIVES.iter().find(|(n, _)| *n == t).map(|(_, r)| *r)
}

fn parse(package: &str, name: &str, file: &Path) -> Msg {
    let text = std::fs::read_to_string(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    let mut constants = Vec::new();
    let mut fields = Vec::new();
    for raw in text.lines() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut parts = line.split_whitespace();
        let (Some(ty), Some(rest)) = (parts.next(), parts.next()) else {
            panic!("{}: cannot parse line {raw:?}", file.display());
        };
        if line.contains('=') {
            // Constant: `type NAME=value` (md5 text is `type NAME=value`).
            let (cname, value) = line[ty.len()..].split_once('=').unwrap_or(("", ""));
            constants.push(format!("{ty} {}={}", cname.trim(), value.trim()));
            continue;
        }
        let (base_written, array) = match ty.strip_suffix("[]") {
            Some(b) => (b, true),
            None => {
                assert!(
                    !ty.contains('['),
                    "{}: fixed-size arrays are not supported",
                    file.display()
                );
                (ty, false)
            }
        };
        let base = if primitive(base_written).is_some() {
            base_written.to_string()
        } else if base_written == "Header" {
            "std_msgs/Header".to_string()
        } else if base_written.contains('/') {
            base_written.to_string()
        } else {
            format!("{package}/{base_written}")
        };
        fields.push(Field {
            written: ty.to_string(),
            base,
            array,
            name: rest.to_string(),
        });
    }
    Msg {
        package: package.to_string(),
        name: name.to_string(),
        text,
        constants,
        fields,
        file: file.to_path_buf(),
    }
}

fn md5_of(full: &str, msgs: &BTreeMap<String, Msg>, memo: &mut BTreeMap<String, String>) -> String {
    if let Some(m) = memo.get(full) {
        return m.clone();
    }
    let msg = msgs
        .get(full)
        .unwrap_or_else(|| panic!("message type {full} has no .msg file"));
    let mut lines: Vec<String> = msg.constants.clone();
    for f in &msg.fields {
        if primitive(&f.base).is_some() {
            lines.push(format!("{} {}", f.written, f.name));
        } else {
            lines.push(format!("{} {}", md5_of(&f.base, msgs, memo), f.name));
        }
    }
    let digest = Md5::digest(lines.join("\n").as_bytes());
    let hex: String = digest.iter().fold(String::new(), |mut s, b| {
        let _ = write!(s, "{b:02x}");
        s
    });
    memo.insert(full.to_string(), hex.clone());
    hex
}

/// Nested message types in depth-first order of first use, each once (genmsg's order).
fn deps(full: &str, msgs: &BTreeMap<String, Msg>, out: &mut Vec<String>) {
    let msg = &msgs[full];
    for f in &msg.fields {
        if primitive(&f.base).is_none() && !out.contains(&f.base) {
            out.push(f.base.clone());
            deps(&f.base, msgs, out);
        }
    }
}

fn full_text(full: &str, msgs: &BTreeMap<String, Msg>) -> String {
    let mut buf = String::new();
    buf.push_str(&msgs[full].text);
    buf.push('\n');
    let mut d = Vec::new();
    deps(full, msgs, &mut d);
    for t in d {
        buf.push_str(&"=".repeat(80));
        buf.push('\n');
        let _ = writeln!(buf, "MSG: {t}");
        buf.push_str(&msgs[&t].text);
        buf.push('\n');
    }
    buf.pop();
    buf
}

fn rust_type(f: &Field) -> String {
    let base = match primitive(&f.base) {
        Some(r) => r.to_string(),
        None => {
            let (pkg, name) = f.base.split_once('/').unwrap_or(("", &f.base));
            format!("super::{pkg}::{name}")
        }
    };
    if f.array {
        format!("Vec<{base}>")
    } else {
        base
    }
}

fn main() {
    let manifest =
        PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let root = manifest.join("../../ros/msg");
    println!("cargo:rerun-if-changed={}", root.display());
    let mut msgs = BTreeMap::new();
    let mut add_dir = |dir: &Path, package: &str| {
        println!("cargo:rerun-if-changed={}", dir.display());
        let mut entries: Vec<_> = std::fs::read_dir(dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .filter_map(Result::ok)
            .map(|e| e.path())
            .collect();
        entries.sort();
        for p in entries {
            if p.extension().is_some_and(|e| e == "msg") {
                println!("cargo:rerun-if-changed={}", p.display());
                let name = p
                    .file_stem()
                    .and_then(|s| s.to_str())
                    .expect("utf-8 file name")
                    .to_string();
                let m = parse(package, &name, &p);
                msgs.insert(format!("{package}/{name}"), m);
            }
        }
    };
    add_dir(&root, "uvdar_core");
    let mut subdirs: Vec<_> = std::fs::read_dir(&root)
        .expect("ros/msg")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.is_dir())
        .collect();
    subdirs.sort();
    for d in subdirs {
        let pkg = d
            .file_name()
            .and_then(|s| s.to_str())
            .expect("utf-8 dir name")
            .to_string();
        add_dir(&d, &pkg);
    }

    let mut memo = BTreeMap::new();
    let mut by_pkg: BTreeMap<String, String> = BTreeMap::new();
    for (full, msg) in &msgs {
        let md5 = md5_of(full, &msgs, &mut memo);
        let text = full_text(full, &msgs);
        let out = by_pkg.entry(msg.package.clone()).or_default();
        let rel = msg
            .file
            .strip_prefix(manifest.join("../.."))
            .unwrap_or(&msg.file);
        let _ = writeln!(
            out,
            "/// `{full}`, generated from `{}` (md5sum `{md5}`).",
            rel.display()
        );
        let _ = writeln!(out, "#[derive(Debug, Clone, PartialEq, Default)]");
        let _ = writeln!(out, "pub struct {} {{", msg.name);
        for f in &msg.fields {
            let _ = writeln!(out, "    /// `{} {}`", f.written, f.name);
            let _ = writeln!(out, "    pub {}: {},", f.name, rust_type(f));
        }
        let _ = writeln!(out, "}}");
        let _ = writeln!(out, "impl crate::msg::Encode for {} {{", msg.name);
        let _ = writeln!(out, "    fn encode(&self, out: &mut Vec<u8>) {{");
        if msg.fields.is_empty() {
            let _ = writeln!(out, "        let _ = out;");
        }
        for f in &msg.fields {
            let _ = writeln!(
                out,
                "        crate::msg::Encode::encode(&self.{}, out);",
                f.name
            );
        }
        let _ = writeln!(out, "    }}");
        let _ = writeln!(out, "}}");
        let _ = writeln!(out, "impl crate::msg::RosMessage for {} {{", msg.name);
        let _ = writeln!(out, "    const TYPE: &'static str = {full:?};");
        let _ = writeln!(out, "    const MD5SUM: &'static str = {md5:?};");
        let _ = writeln!(out, "    const DEFINITION: &'static str = {text:?};");
        let _ = writeln!(out, "}}");
    }
    let mut code = String::new();
    for (pkg, body) in by_pkg {
        let _ = writeln!(code, "/// Messages of the ROS package `{pkg}`.");
        let _ = writeln!(code, "pub mod {pkg} {{");
        code.push_str(&body);
        let _ = writeln!(code, "}}");
    }
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("msgs.rs");
    std::fs::write(&out, code).unwrap_or_else(|e| panic!("{}: {e}", out.display()));
}
