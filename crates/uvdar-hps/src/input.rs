// SPDX-License-Identifier: MIT OR Apache-2.0
//! Files named from outside (CLI arguments, control requests): only regular files, opened
//! without blocking (a FIFO or device never stalls the caller), read up to a size limit; PNG
//! frames are checked from their header (the `image` crate's limits) before anything is decoded.

use std::fs::{File, Metadata};
use std::io::Read;
use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
use std::path::{Path, PathBuf};

use fpga_regs::map::{FRAME_HEIGHT, FRAME_WIDTH};

/// Largest PNG frame file read (a 752×480 grey PNG is at most ~370 KB even uncompressed).
pub const PNG_MAX_BYTES: u64 = 4 << 20;

/// Why an input file was refused.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// It could not be opened or read.
    #[error("cannot read {}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// Not a regular file (a FIFO, device, socket or directory).
    #[error("{} is a {kind}, not a regular file", path.display())]
    NotRegular {
        /// The file.
        path: PathBuf,
        /// What it is.
        kind: &'static str,
    },
    /// Larger than the limit.
    #[error("{} has {size} bytes, more than the limit of {max}", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Its size.
        size: u64,
        /// The limit.
        max: u64,
    },
    /// Not a decodable PNG, or its header announces more than a frame.
    #[error("{} is not a readable PNG: {reason}", path.display())]
    Decode {
        /// The file.
        path: PathBuf,
        /// What the decoder said.
        reason: String,
    },
    /// Not 8-bit grey.
    #[error("{} is {color}, not 8-bit greyscale", path.display())]
    NotGrey {
        /// The file.
        path: PathBuf,
        /// Its colour type.
        color: String,
    },
    /// Not 752×480.
    #[error("{} is {width}x{height}, expected {FRAME_WIDTH}x{FRAME_HEIGHT}", path.display())]
    WrongSize {
        /// The file.
        path: PathBuf,
        /// Its width.
        width: u32,
        /// Its height.
        height: u32,
    },
}

/// Open `path` for reading with `O_NONBLOCK` (a FIFO without a writer or a device never
/// blocks the open) and `fstat` it; nothing is read.
pub fn open_nonblocking(path: &Path) -> Result<(File, Metadata), InputError> {
    let io = |source| InputError::Io {
        path: path.to_owned(),
        source,
    };
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(nix::libc::O_NONBLOCK | nix::libc::O_NOCTTY)
        .open(path)
        .map_err(io)?;
    let meta = file.metadata().map_err(io)?;
    Ok((file, meta))
}

/// Refuse `meta` (of `path`) unless it is a regular file of at most `max` bytes.
pub fn check_regular(path: &Path, meta: &Metadata, max: u64) -> Result<(), InputError> {
    let t = meta.file_type();
    if !t.is_file() {
        let kind = if t.is_fifo() {
            "fifo"
        } else if t.is_char_device() || t.is_block_device() {
            "device"
        } else if t.is_socket() {
            "socket"
        } else if t.is_dir() {
            "directory"
        } else {
            "special file"
        };
        return Err(InputError::NotRegular {
            path: path.to_owned(),
            kind,
        });
    }
    if meta.len() > max {
        return Err(InputError::TooLarge {
            path: path.to_owned(),
            size: meta.len(),
            max,
        });
    }
    Ok(())
}

/// Read `path` whole if it is a regular file of at most `max` bytes. The file is opened with
/// `O_NONBLOCK` and checked with `fstat` before anything is read, so a FIFO without a writer or
/// a device such as `/dev/zero` is refused at once.
pub fn read_regular(path: &Path, max: u64) -> Result<Vec<u8>, InputError> {
    let (file, meta) = open_nonblocking(path)?;
    check_regular(path, &meta, max)?;
    // The file may grow after fstat: never read more than the limit.
    let mut bytes = Vec::with_capacity(usize::try_from(meta.len()).unwrap_or(0));
    file.take(max + 1)
        .read_to_end(&mut bytes)
        .map_err(|source| InputError::Io {
            path: path.to_owned(),
            source,
        })?;
    if bytes.len() as u64 > max {
        return Err(InputError::TooLarge {
            path: path.to_owned(),
            size: bytes.len() as u64,
            max,
        });
    }
    Ok(bytes)
}

/// Read a 752×480 8-bit grey PNG frame. The decoder's limits refuse a larger image from its
/// header, before any pixel is decoded or allocated.
pub fn load_frame_png(path: &Path) -> Result<Vec<u8>, InputError> {
    let bytes = read_regular(path, PNG_MAX_BYTES)?;
    decode_frame_png(path, bytes)
}

/// Decode PNG `bytes` as one 752×480 grey frame (header checked first); `path` is for
/// messages.
pub fn decode_frame_png(path: &Path, bytes: Vec<u8>) -> Result<Vec<u8>, InputError> {
    let decode = |reason: String| InputError::Decode {
        path: path.into(),
        reason,
    };
    let mut limits = image::Limits::default();
    limits.max_image_width = u32::try_from(FRAME_WIDTH).ok();
    limits.max_image_height = u32::try_from(FRAME_HEIGHT).ok();
    // One grey frame plus the decoder's working rows.
    limits.max_alloc = Some(4 << 20);
    let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| decode(crate::error::chain(&e)))?;
    reader.limits(limits);
    let img = reader.decode().map_err(|e| match e {
        image::ImageError::Limits(_) => decode(format!(
            "larger than {FRAME_WIDTH}x{FRAME_HEIGHT} (refused from the header)"
        )),
        other => decode(other.to_string()),
    })?;
    let image::DynamicImage::ImageLuma8(grey) = img else {
        return Err(InputError::NotGrey {
            path: path.into(),
            color: format!("{:?}", img.color()),
        });
    };
    let (width, height) = grey.dimensions();
    if (width as usize, height as usize) != (FRAME_WIDTH, FRAME_HEIGHT) {
        return Err(InputError::WrongSize {
            path: path.into(),
            width,
            height,
        });
    }
    Ok(grey.into_raw())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png(w: u32, h: u32) -> Vec<u8> {
        let mut out = Vec::new();
        let img = image::GrayImage::new(w, h);
        img.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)
            .unwrap();
        out
    }

    #[test]
    fn fifos_and_devices_are_refused_without_blocking() {
        let d = tempfile::tempdir().unwrap();
        let fifo = d.path().join("f.png");
        nix::unistd::mkfifo(&fifo, nix::sys::stat::Mode::S_IRWXU).unwrap();
        let t = std::time::Instant::now();
        let e = read_regular(&fifo, 100).unwrap_err();
        assert!(
            matches!(e, InputError::NotRegular { kind: "fifo", .. }),
            "{e}",
            e = crate::error::chain(&e)
        );
        assert!(t.elapsed() < std::time::Duration::from_secs(1));
        let e = read_regular(Path::new("/dev/zero"), 100).unwrap_err();
        assert!(
            matches!(e, InputError::NotRegular { kind: "device", .. }),
            "{e}",
            e = crate::error::chain(&e)
        );
        let e = read_regular(d.path(), 100).unwrap_err();
        assert!(
            matches!(e, InputError::NotRegular { .. }),
            "{e}",
            e = crate::error::chain(&e)
        );
        let big = d.path().join("big");
        std::fs::write(&big, vec![0u8; 101]).unwrap();
        assert!(matches!(
            read_regular(&big, 100).unwrap_err(),
            InputError::TooLarge { size: 101, .. }
        ));
    }

    /// A 752×480 PNG whose header claims `w`×`h` (CRC fixed): a decoder that trusted the
    /// header would allocate `w`×`h` bytes.
    fn png_claiming(w: u32, h: u32) -> Vec<u8> {
        let mut b = png(752, 480);
        // Signature (8), length (4), "IHDR" (4), then width and height.
        b[16..20].copy_from_slice(&w.to_be_bytes());
        b[20..24].copy_from_slice(&h.to_be_bytes());
        let crc = crc32fast::hash(&b[12..29]);
        b[29..33].copy_from_slice(&crc.to_be_bytes());
        b
    }

    #[test]
    fn a_huge_png_is_refused_from_its_header() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("huge.png");
        std::fs::write(&p, png_claiming(20_000, 20_000)).unwrap();
        let e = load_frame_png(&p).unwrap_err();
        assert!(
            crate::error::chain(&e).contains("refused from the header"),
            "{e}",
            e = crate::error::chain(&e)
        );
        let p = d.path().join("ok.png");
        std::fs::write(&p, png(752, 480)).unwrap();
        assert_eq!(load_frame_png(&p).unwrap().len(), 752 * 480);
        let p = d.path().join("small.png");
        std::fs::write(&p, png(10, 10)).unwrap();
        assert!(matches!(
            load_frame_png(&p).unwrap_err(),
            InputError::WrongSize { width: 10, .. }
        ));
    }
}
