// SPDX-License-Identifier: MIT OR Apache-2.0
//! The channel list of UVDAR's data, shared by the MCAP recordings ([`crate::RecordingWriter`])
//! and the live Foxglove WebSocket server (`uvdar-live`): one definition of every channel's
//! topic, schema name, encodings and schema data, so a layout made for a recording works
//! unchanged on the live connection.
//!
//! The per-frame messages themselves come from [`crate::encode::frame_messages`] and
//! [`crate::encode::raw_image_in_place`], also used by both.

use crate::proto::schema_data;
use crate::writer::Topic;

/// Message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "protobuf";
/// Schema encoding of every channel (the schema data is a binary `FileDescriptorSet`).
pub const SCHEMA_ENCODING: &str = "protobuf";

/// The topics a frame can produce, in the order their messages are written
/// ([`Topic::Log`] is not a frame topic).
pub const FRAME_TOPICS: [Topic; 6] = [
    Topic::Image,
    Topic::Annotations,
    Topic::Detections,
    Topic::Blinkers,
    Topic::Truth,
    Topic::Status,
];

impl Topic {
    /// The message encoding ([`MESSAGE_ENCODING`]).
    pub fn encoding(self) -> &'static str {
        MESSAGE_ENCODING
    }

    /// The schema encoding ([`SCHEMA_ENCODING`]).
    pub fn schema_encoding(self) -> &'static str {
        SCHEMA_ENCODING
    }

    /// The schema data: a binary `FileDescriptorSet` with the file defining
    /// [`Topic::schema`] and everything it imports, dependencies first.
    pub fn schema_data(self) -> Vec<u8> {
        // Every schema name is defined in proto/ (checked by the tests below).
        schema_data(self.schema()).unwrap_or_default()
    }
}

/// One channel as announced to a reader: everything but the messages.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelDef {
    /// Which channel.
    pub topic: Topic,
    /// Topic name (e.g. `/uvdar/blinkers`).
    pub name: &'static str,
    /// Fully-qualified protobuf message name.
    pub schema_name: &'static str,
    /// Message encoding.
    pub encoding: &'static str,
    /// Schema encoding.
    pub schema_encoding: &'static str,
    /// Binary `FileDescriptorSet`.
    pub schema_data: Vec<u8>,
}

impl ChannelDef {
    /// The definition of `topic`.
    pub fn of(topic: Topic) -> Self {
        Self {
            topic,
            name: topic.name(),
            schema_name: topic.schema(),
            encoding: topic.encoding(),
            schema_encoding: topic.schema_encoding(),
            schema_data: topic.schema_data(),
        }
    }
}

/// The definitions of `topics`, in the given order.
pub fn channel_defs(topics: &[Topic]) -> Vec<ChannelDef> {
    topics.iter().map(|&t| ChannelDef::of(t)).collect()
}

#[cfg(test)]
mod tests {
    use prost::Message as _;
    use prost_types::FileDescriptorSet;

    use super::*;

    #[test]
    fn every_topic_has_a_schema_that_defines_its_message() {
        for def in channel_defs(&Topic::ALL) {
            let set = FileDescriptorSet::decode(def.schema_data.as_slice()).expect("valid set");
            let (package, name) = def.schema_name.rsplit_once('.').expect("qualified");
            assert!(
                set.file
                    .iter()
                    .any(|f| f.package() == package
                        && f.message_type.iter().any(|m| m.name() == name)),
                "{}",
                def.name
            );
            assert_eq!(
                (def.encoding, def.schema_encoding),
                ("protobuf", "protobuf")
            );
        }
    }

    #[test]
    fn frame_topics_are_every_topic_but_log() {
        for t in Topic::ALL {
            assert_eq!(FRAME_TOPICS.contains(&t), t != Topic::Log, "{t:?}");
        }
    }
}
