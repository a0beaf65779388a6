// SPDX-License-Identifier: MIT OR Apache-2.0
//! Protobuf message types generated from `proto/` at build time (protox + prost-build, no
//! protoc), and the schema data written into recordings.

use prost::Message as _;
use prost_types::FileDescriptorSet;

/// Foxglove's schemas (written from their documented field numbers).
#[allow(missing_docs, clippy::all)]
pub mod foxglove {
    include!(concat!(env!("OUT_DIR"), "/foxglove.rs"));
}

/// UVDAR's own messages (`proto/uvdar.proto`).
#[allow(missing_docs, clippy::all)]
pub mod uvdar {
    include!(concat!(env!("OUT_DIR"), "/uvdar.rs"));
}

/// Every file of `proto/` plus its imports, as a binary FileDescriptorSet.
pub const DESCRIPTORS: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/descriptors.bin"));

/// The FileDescriptorSet for one fully-qualified message name (e.g. `foxglove.RawImage`): the
/// file that defines it and everything that file imports, dependencies first — what
/// `protoc --include_imports --descriptor_set_out` would give for that file.
///
/// Returns `None` for a name not defined in `proto/`.
pub fn schema_data(full_name: &str) -> Option<Vec<u8>> {
    let all = FileDescriptorSet::decode(DESCRIPTORS).ok()?;
    let (package, name) = full_name.rsplit_once('.')?;
    let file = all
        .file
        .iter()
        .find(|f| f.package() == package && f.message_type.iter().any(|m| m.name() == name))?;
    let mut wanted: Vec<String> = Vec::new();
    collect(&all, file.name(), &mut wanted);
    let set = FileDescriptorSet {
        file: wanted
            .iter()
            .filter_map(|n| all.file.iter().find(|f| f.name() == n).cloned())
            .collect(),
    };
    Some(set.encode_to_vec())
}

/// Depth-first: a file's dependencies are pushed before the file itself.
fn collect(all: &FileDescriptorSet, name: &str, out: &mut Vec<String>) {
    if out.iter().any(|n| n == name) {
        return;
    }
    if let Some(f) = all.file.iter().find(|f| f.name() == name) {
        for dep in &f.dependency {
            collect(all, dep, out);
        }
        out.push(name.to_owned());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn files_of(name: &str) -> Vec<String> {
        let data = schema_data(name).expect("known message");
        let set = FileDescriptorSet::decode(data.as_slice()).expect("valid set");
        set.file.iter().map(|f| f.name().to_owned()).collect()
    }

    #[test]
    fn raw_image_schema_carries_timestamp_first() {
        assert_eq!(
            files_of("foxglove.RawImage"),
            ["google/protobuf/timestamp.proto", "foxglove/RawImage.proto"]
        );
    }

    #[test]
    fn annotations_schema_has_all_imports_once() {
        let files = files_of("foxglove.ImageAnnotations");
        assert_eq!(
            files.last().map(String::as_str),
            Some("foxglove/ImageAnnotations.proto")
        );
        for f in [
            "foxglove/Color.proto",
            "foxglove/Point2.proto",
            "foxglove/TextAnnotation.proto",
        ] {
            assert_eq!(files.iter().filter(|n| *n == f).count(), 1, "{f}");
        }
    }

    #[test]
    fn every_uvdar_message_is_found_and_unknown_is_not() {
        for m in ["Detections", "Blinkers", "Status", "TwinTruth"] {
            assert!(files_of(&format!("uvdar.{m}")).contains(&"uvdar.proto".to_owned()));
        }
        assert!(schema_data("uvdar.Nope").is_none());
        assert!(schema_data("nodots").is_none());
    }
}
