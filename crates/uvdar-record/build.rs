// SPDX-License-Identifier: MIT OR Apache-2.0
//! Compiles `proto/*.proto` without protoc: protox parses the files into a FileDescriptorSet, which
//! is both embedded (MCAP schema data) and fed to prost-build for the Rust message types.

use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR")?).join("../../proto");
    let files = [
        "uvdar.proto",
        "foxglove/RawImage.proto",
        "foxglove/ImageAnnotations.proto",
        "foxglove/Log.proto",
    ];
    for f in &files {
        println!("cargo:rerun-if-changed={}", root.join(f).display());
    }
    println!("cargo:rerun-if-changed={}", root.join("foxglove").display());
    // No source info: the descriptors go into every recording and should stay small.
    let mut compiler = protox::Compiler::new([&root])?;
    compiler
        .include_imports(true)
        .include_source_info(false)
        .open_files(files)?;
    let out = PathBuf::from(std::env::var("OUT_DIR")?);
    std::fs::write(
        out.join("descriptors.bin"),
        compiler.encode_file_descriptor_set(),
    )?;
    let fds = compiler.file_descriptor_set();
    prost_build::Config::new().compile_fds(fds)?;
    Ok(())
}
