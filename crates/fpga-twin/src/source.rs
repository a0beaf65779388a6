// SPDX-License-Identifier: MIT OR Apache-2.0
//! Camera frame sources of the twin: the synthetic scene, a folder of PNG frames, or black.

use std::path::{Path, PathBuf};

use crate::frame::{Frame, FrameError};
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
