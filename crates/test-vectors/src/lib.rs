// SPDX-License-Identifier: MIT OR Apache-2.0
//! Where the reference vectors are, for the tests and benchmarks of every crate.
//!
//! The vectors (`ht4d/`, `fast/`, `sequences/`: upstream's exact outputs) are kept in the
//! repository, in this crate's `data/`, byte for byte as the project's shared folder holds them,
//! so a fresh clone alone passes its tests. `$UVDAR_VECTORS` points elsewhere if set. Whenever
//! the shared folder (`../shared/vectors` beside the repository) is present, a test checks that
//! the copy equals it, file by file, so nobody can tune an expected output in one place. The path
//! is fixed at compile time relative to this crate, so binaries built for armv7 and run under
//! qemu-arm find them too.
#![forbid(unsafe_code)]

use std::path::PathBuf;

/// The vectors' root: `$UVDAR_VECTORS`, or the repository's copy in this crate's `data/`.
pub fn root() -> PathBuf {
    std::env::var_os("UVDAR_VECTORS")
        .map(PathBuf::from)
        .unwrap_or_else(in_repo)
}

/// The repository's copy.
pub fn in_repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data")
}

/// The project's shared folder the copy was taken from (`../shared/vectors` beside the
/// repository); it may not exist.
pub fn shared() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/vectors")
}

/// `root()/part` (e.g. `"fast"`, `"ht4d/s02_moving3"`).
///
/// # Panics
/// If that is not a directory: the tests cannot run without their vectors, and the message
/// says where they were looked for and how to point elsewhere.
pub fn dir(part: &str) -> PathBuf {
    let dir = root().join(part);
    assert!(
        dir.is_dir(),
        "reference vectors not found at {} (set UVDAR_VECTORS to the folder holding ht4d/ and fast/, or unset it for the repository's copy)",
        dir.display()
    );
    dir
}

/// The FAST vector frames (`fast/<frame>/` folders holding an `expected.json`), sorted by name.
///
/// # Panics
/// If the folder is missing or holds fewer than the 13 shared frames.
pub fn fast_frames() -> Vec<PathBuf> {
    let fast = dir("fast");
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(&fast)
        .unwrap_or_else(|e| panic!("cannot list {}: {e}", fast.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("expected.json").is_file())
        .collect();
    dirs.sort();
    assert!(
        dirs.len() >= 13,
        "expected the 13 shared FAST vectors in {}, found {}",
        fast.display(),
        dirs.len()
    );
    dirs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_vectors_are_found_and_hold_both_parts() {
        assert!(dir("ht4d").join("s01_static_single/stream.jsonl").is_file());
        assert!(dir("fast").join("f01_basic/image.png").is_file());
    }

    #[test]
    fn fast_frames_are_sorted_and_complete() {
        let frames = fast_frames();
        assert!(frames.windows(2).all(|w| w[0] < w[1]));
        assert!(frames.iter().any(|f| f.ends_with("f11_two_suns")));
    }

    /// Every file below `dir`, relative to it, sorted.
    fn files(dir: &std::path::Path) -> Vec<PathBuf> {
        let mut out = Vec::new();
        let mut todo = vec![dir.to_path_buf()];
        while let Some(d) = todo.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    todo.push(p);
                } else {
                    out.push(p.strip_prefix(dir).unwrap().to_path_buf());
                }
            }
        }
        out.sort();
        out
    }

    #[test]
    fn the_repository_copy_equals_the_shared_vectors_byte_for_byte() {
        let shared = shared();
        if !shared.is_dir() {
            eprintln!("skipped: no shared vectors at {}", shared.display());
            return;
        }
        let ours = in_repo();
        let (a, b) = (files(&shared), files(&ours));
        assert_eq!(
            a,
            b,
            "the same files in {} and {}",
            shared.display(),
            ours.display()
        );
        assert!(a.len() > 100, "{} files", a.len());
        for f in &a {
            let x = std::fs::read(shared.join(f)).unwrap();
            let y = std::fs::read(ours.join(f)).unwrap();
            assert!(x == y, "{} differs from the shared vectors", f.display());
        }
    }

    #[test]
    #[should_panic(expected = "reference vectors not found at")]
    fn a_missing_part_is_reported_with_its_path() {
        dir("no-such-part");
    }
}
