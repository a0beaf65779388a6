// SPDX-License-Identifier: MIT OR Apache-2.0
//! Replaying the image channel of an MCAP recording written by `uvdar-record` as the twin's
//! camera, and the errors for recordings that cannot be replayed.

mod common;

#[cfg(test)]
mod tests {
    use std::io::Cursor;

    use fpga_twin::{FrameSource, SourceError};
    use uvdar_record::{FrameRecord, Image, RecordingMetadata, RecordingWriter, WriterSettings};

    use crate::common::{scene, TempDir};

    fn write(path: &std::path::Path, images: &[Option<Image>]) {
        let settings = WriterSettings {
            image_every: 1,
            ..WriterSettings::default()
        };
        let mut w = RecordingWriter::new(
            Cursor::new(Vec::new()),
            &settings,
            &RecordingMetadata::default(),
        )
        .unwrap();
        for (k, img) in images.iter().enumerate() {
            let mut rec = FrameRecord {
                frame: k as u64,
                log_time_ns: 1_000_000 + 16_666_667 * k as u64,
                image: img.clone(),
                markers: vec![uvdar_record::Pixel { x: 5, y: 6 }],
                ..FrameRecord::default()
            };
            w.write_frame(&mut rec, 0, "").unwrap();
        }
        std::fs::write(path, w.finish().unwrap().into_inner()).unwrap();
    }

    #[test]
    fn recorded_images_replay_in_order_and_loop() {
        let dir = TempDir::new("mcap");
        let scene = scene(9);
        let frames: Vec<_> = (0..3).map(|k| scene.render(k).0).collect();
        let images: Vec<Option<Image>> = frames
            .iter()
            .map(|f| Image::from_pixels(752, 480, f.pixels()))
            .collect();
        let path = dir.0.join("rec.mcap");
        write(&path, &images);
        let src = FrameSource::mcap(&path, 100).unwrap();
        for k in 0..4u64 {
            assert_eq!(
                src.frame(k).unwrap().frame,
                frames[(k % 3) as usize],
                "frame {k}"
            );
        }
        let FrameSource::Frames(kept) = FrameSource::mcap(&path, 2).unwrap() else {
            panic!("frames")
        };
        assert_eq!(kept.len(), 2);
    }

    #[test]
    fn unusable_recordings_are_typed_errors() {
        let dir = TempDir::new("mcap-bad");
        let not_mcap = dir.0.join("x.mcap");
        std::fs::write(&not_mcap, b"hello").unwrap();
        assert!(matches!(
            FrameSource::mcap(&not_mcap, 10),
            Err(SourceError::Mcap { .. })
        ));
        let small = dir.0.join("small.mcap");
        write(&small, &[Some(Image::zeroed(64, 48))]);
        assert!(matches!(
            FrameSource::mcap(&small, 10),
            Err(SourceError::McapImage {
                index: 0,
                width: 64,
                height: 48,
                ..
            })
        ));
        let empty = dir.0.join("empty.mcap");
        // Frames without images (image decimation dropped them all).
        write(&empty, &[None, None]);
        let r = FrameSource::mcap(&empty, 10);
        assert!(matches!(r, Err(SourceError::NoImages { .. })), "{r:?}");
    }
}
