// SPDX-License-Identifier: MIT OR Apache-2.0
//! Camera frame sources of the twin: the synthetic scene, a folder of PNG frames, the images
//! of an MCAP recording, or black.

use std::path::{Path, PathBuf};

use crate::frame::{Frame, FrameError, HEIGHT, WIDTH};
use crate::scene::{FrameTruth, Scene};

/// Errors of a frame source.
#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    /// The PNG folder could not be listed.
    #[error("cannot list frame folder {path}")]
    List {
        /// The folder.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The PNG folder holds no `*.png` file.
    #[error("frame folder {path} holds no .png file")]
    Empty {
        /// The folder.
        path: PathBuf,
    },
    /// A frame file is unusable.
    #[error("bad frame file")]
    Frame(#[from] FrameError),
    /// An MCAP recording could not be read.
    #[error("cannot read recording {path}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The reader's error.
        #[source]
        source: uvdar_record::read::ReadError,
    },
    /// An image of the recording is not 752×480 mono8.
    #[error("image {index} of {path} is {width}x{height} {encoding}, expected 752x480 mono8")]
    McapImage {
        /// The file.
        path: PathBuf,
        /// Index of the image in the recording.
        index: usize,
        /// Its width.
        width: u32,
        /// Its height.
        height: u32,
        /// Its encoding.
        encoding: String,
    },
    /// The recording holds no image.
    #[error("recording {path} holds no image on its image channel")]
    NoImages {
        /// The file.
        path: PathBuf,
    },
}

/// One camera frame and, for synthetic scenes, its ground truth.
#[derive(Debug, Clone)]
pub struct SourceFrame {
    /// The pixels.
    pub frame: Frame,
    /// What the scene drew (`None` for replayed files).
    pub truth: Option<FrameTruth>,
}

/// Where camera frames come from.
#[derive(Debug)]
pub enum FrameSource {
    /// The synthetic scene; frame k of the source is scene frame k.
    Scene(Box<Scene>),
    /// PNG files of a folder in file-name order, looping.
    Pngs(Vec<PathBuf>),
    /// Frames held in memory (an MCAP recording's images), in order, looping.
    Frames(Vec<Frame>),
    /// All-black frames (no detections).
    Black,
}

impl FrameSource {
    /// A source replaying every `*.png` in `dir`, sorted by file name. Files are decoded when
    /// their frame is due, so a bad file is reported then (and at `open` for the first one).
    pub fn png_folder(dir: &Path) -> Result<Self, SourceError> {
        let list = std::fs::read_dir(dir).map_err(|source| SourceError::List {
            path: dir.to_owned(),
            source,
        })?;
        let mut files: Vec<PathBuf> = list
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")))
            .collect();
        files.sort();
        let Some(first) = files.first() else {
            return Err(SourceError::Empty {
                path: dir.to_owned(),
            });
        };
        Frame::load_png(first)?;
        Ok(Self::Pngs(files))
    }

    /// A source replaying the images of an MCAP recording written by `uvdar-record` (its
    /// `foxglove.RawImage` channel), in file order, looping. At most `max_frames` images are
    /// kept in memory (360 960 bytes each); later ones are ignored.
    pub fn mcap(path: &Path, max_frames: usize) -> Result<Self, SourceError> {
        let rec =
            uvdar_record::read::Recording::open(path).map_err(|source| SourceError::Mcap {
                path: path.to_owned(),
                source,
            })?;
        let mut frames = Vec::new();
        let mut bad = None;
        let mut index = 0;
        let scan = rec.frames(|f| {
            let Some(img) = f.image else { return Ok(()) };
            let ok = img.width as usize == WIDTH
                && img.height as usize == HEIGHT
                && img.encoding == "mono8"
                && img.step as usize == WIDTH;
            if !ok && bad.is_none() {
                bad = Some(SourceError::McapImage {
                    path: path.to_owned(),
                    index,
                    width: img.width,
                    height: img.height,
                    encoding: img.encoding.clone(),
                });
            }
            if ok && bad.is_none() && frames.len() < max_frames {
                // Size checked just above.
                frames.extend(Frame::new(img.data).ok());
            }
            index += 1;
            Ok(())
        });
        scan.map_err(|source| SourceError::Mcap {
            path: path.to_owned(),
            source,
        })?;
        if let Some(e) = bad {
            return Err(e);
        }
        if frames.is_empty() {
            return Err(SourceError::NoImages {
                path: path.to_owned(),
            });
        }
        Ok(Self::Frames(frames))
    }

    /// Frame number `k` of the source.
    pub fn frame(&self, k: u64) -> Result<SourceFrame, SourceError> {
        match self {
            FrameSource::Scene(scene) => {
                let (frame, truth) = scene.render(k);
                Ok(SourceFrame {
                    frame,
                    truth: Some(truth),
                })
            }
            FrameSource::Pngs(files) => {
                // k mod len < len, a usize.
                #[allow(clippy::cast_possible_truncation)]
                let i = (k % files.len() as u64) as usize;
                Ok(SourceFrame {
                    frame: Frame::load_png(&files[i])?,
                    truth: None,
                })
            }
            FrameSource::Frames(frames) => {
                // k mod len < len, a usize.
                #[allow(clippy::cast_possible_truncation)]
                let i = (k % frames.len().max(1) as u64) as usize;
                let frame = frames.get(i).cloned().unwrap_or_else(Frame::black);
                Ok(SourceFrame { frame, truth: None })
            }
            FrameSource::Black => Ok(SourceFrame {
                frame: Frame::black(),
                truth: None,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_folder_replays_in_name_order_and_loops() {
        let dir = std::env::temp_dir().join(format!("twin-pngs-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        assert!(matches!(
            FrameSource::png_folder(&dir),
            Err(SourceError::Empty { .. })
        ));
        for (name, v) in [("b.png", 2u8), ("a.png", 1), ("c.PNG", 3)] {
            image::GrayImage::from_pixel(752, 480, image::Luma([v]))
                .save(dir.join(name))
                .unwrap();
        }
        std::fs::write(dir.join("notes.txt"), "ignored").unwrap();
        let src = FrameSource::png_folder(&dir).unwrap();
        let vals: Vec<u8> = (0..4)
            .map(|k| src.frame(k).unwrap().frame.at(0, 0))
            .collect();
        assert_eq!(vals, [1, 2, 3, 1]);
        assert!(src.frame(0).unwrap().truth.is_none());
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(matches!(
            FrameSource::png_folder(&dir),
            Err(SourceError::List { .. })
        ));
    }
}
