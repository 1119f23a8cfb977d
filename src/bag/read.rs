//! Reading a rosbag2 recording: a `.mcap` or `.db3` file, or a bag folder
//! whose `metadata.yaml` names its files; MCAP streamed through mcap's
//! sans-io linear reader (a fixed buffer per record, never the whole file),
//! SQLite through `bag::sqlite` (the `sqlite` feature); the wanted topics' messages decoded
//! from CDR ([`super::cdr`]).

use std::collections::BTreeMap;
use std::io::Read as _;
use std::path::{Path, PathBuf};

use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::cdr;
use crate::error::{Error, Result};

/// Largest MCAP record basecal reads, bytes (a joint state is about 200 B;
/// rosbag2's chunks are about 1 MiB).
pub const MAX_RECORD_BYTES: usize = 256 << 20;

/// What a topic carries, as the import wants it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TopicKind {
    /// `sensor_msgs/msg/JointState`.
    JointState,
    /// `std_msgs/msg/UInt32`.
    UInt32,
}

impl TopicKind {
    /// The ROS type name.
    pub fn type_name(self) -> &'static str {
        match self {
            TopicKind::JointState => cdr::JOINT_STATE_TYPE,
            TopicKind::UInt32 => cdr::UINT32_TYPE,
        }
    }
}

/// One decoded message: its log time (ns) and content.
#[derive(Debug, Clone, PartialEq)]
pub enum Decoded {
    /// A joint state.
    JointState(cdr::JointState),
    /// A `UInt32`'s `data`.
    UInt32(u32),
}

/// A bag's storage.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Storage {
    /// MCAP files (rosbag2's default since Iron).
    Mcap,
    /// SQLite `.db3` files (rosbag2's default before Iron).
    Sqlite,
}

/// The files of a bag, in the order they are read (a split bag's in its
/// `metadata.yaml`'s `relative_file_paths` order, which is time order).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagFiles {
    /// Their storage.
    pub storage: Storage,
    /// The files, each a path that exists or is named by the bag's `metadata.yaml`.
    pub files: Vec<PathBuf>,
}

/// Most files a split bag's `metadata.yaml` may name.
pub const MAX_BAG_FILES: usize = 10_000;

/// The storage a single file's name says: `.db3` is SQLite, anything else MCAP.
fn storage_of_file(path: &Path) -> Storage {
    if path.extension().is_some_and(|e| e == "db3") {
        Storage::Sqlite
    } else {
        Storage::Mcap
    }
}

/// The files of a bag: a `.mcap` or `.db3` file itself, or those a bag
/// folder's `metadata.yaml` names (`storage_identifier` `mcap` or `sqlite3`;
/// a compressed bag is refused with a message).
pub fn bag_files(bag: &Path) -> Result<BagFiles> {
    let metadata = std::fs::metadata(bag).map_err(|error| Error::Io {
        path: bag.to_path_buf(),
        error,
    })?;
    if !metadata.is_dir() {
        return Ok(BagFiles {
            storage: storage_of_file(bag),
            files: vec![bag.to_path_buf()],
        });
    }
    let yaml_path = bag.join("metadata.yaml");
    let text = crate::files::read_text(&yaml_path, crate::files::Input::UrKinematics)?;
    let docs = yaml_rust2::YamlLoader::load_from_str(&text)
        .map_err(|e| Error::invalid(&yaml_path, "", format!("not YAML: {e}")))?;
    let info = docs
        .first()
        .map(|d| &d["rosbag2_bagfile_information"])
        .ok_or_else(|| Error::invalid(&yaml_path, "", "empty"))?;
    let field = |name: &str| format!("rosbag2_bagfile_information.{name}");
    let storage = match info["storage_identifier"].as_str().unwrap_or("") {
        "mcap" => Storage::Mcap,
        "sqlite3" => Storage::Sqlite,
        other => {
            return Err(Error::invalid(
                &yaml_path,
                field("storage_identifier"),
                format!(
                    "storage '{}' is not supported: basecal reads mcap and sqlite3 bags",
                    crate::names::text_escape(other)
                ),
            ));
        }
    };
    let compression = info["compression_format"].as_str().unwrap_or("");
    if !compression.is_empty() {
        return Err(Error::invalid(
            &yaml_path,
            field("compression_format"),
            format!(
                "the bag is compressed ('{}', mode '{}'): basecal reads uncompressed bags (`ros2 bag convert` writes an uncompressed copy)",
                crate::names::text_escape(compression),
                crate::names::text_escape(info["compression_mode"].as_str().unwrap_or(""))
            ),
        ));
    }
    let names = info["relative_file_paths"].as_vec().map(Vec::as_slice).unwrap_or(&[]);
    if names.is_empty() {
        return Err(Error::invalid(
            &yaml_path,
            field("relative_file_paths"),
            "names no file",
        ));
    }
    if names.len() > MAX_BAG_FILES {
        return Err(Error::invalid(
            &yaml_path,
            field("relative_file_paths"),
            format!("names {} files, more than {MAX_BAG_FILES}", names.len()),
        ));
    }
    let mut files = Vec::with_capacity(names.len());
    for (i, name) in names.iter().enumerate() {
        match name.as_str() {
            // A name is relative to the bag folder, and stays inside it.
            Some(name)
                if !name.is_empty()
                    && Path::new(name)
                        .components()
                        .all(|c| matches!(c, std::path::Component::Normal(_))) =>
            {
                files.push(bag.join(name));
            }
            _ => {
                return Err(Error::invalid(
                    &yaml_path,
                    field(&format!("relative_file_paths[{i}]")),
                    "not a file name inside the bag folder",
                ));
            }
        }
    }
    Ok(BagFiles { storage, files })
}

/// An error unless `path` is a regular file (`what` it should be, for the message).
pub fn check_regular_file(path: &Path, what: &str) -> Result<()> {
    let metadata = std::fs::metadata(path).map_err(|error| Error::Io {
        path: path.to_path_buf(),
        error,
    })?;
    if !metadata.is_file() {
        return Err(Error::invalid(path, "", format!("is not a regular file ({what})")));
    }
    Ok(())
}

/// Decodes one CDR message of `kind`; the error names the file, the topic
/// and the message's index.
pub fn decode(path: &Path, topic: &str, index: usize, kind: TopicKind, data: &[u8]) -> Result<Decoded> {
    match kind {
        TopicKind::JointState => cdr::decode_joint_state(data).map(Decoded::JointState),
        TopicKind::UInt32 => cdr::decode_uint32(data).map(Decoded::UInt32),
    }
    .map_err(|message| {
        Error::invalid(
            path,
            format!("topic '{}' message {index}", crate::names::text_escape(topic)),
            format!("does not decode as {}: {message}", kind.type_name()),
        )
    })
}

/// A wanted topic's type and serialization checked: the error names the
/// file and the topic.
pub fn check_topic(path: &Path, topic: &str, kind: TopicKind, type_name: &str, encoding: &str) -> Result<()> {
    if type_name != kind.type_name() {
        return Err(Error::invalid(
            path,
            format!("topic '{}'", crate::names::text_escape(topic)),
            format!(
                "is of type '{}', not {}",
                crate::names::text_escape(type_name),
                kind.type_name()
            ),
        ));
    }
    if encoding != "cdr" {
        return Err(Error::invalid(
            path,
            format!("topic '{}'", crate::names::text_escape(topic)),
            format!("messages encoded as '{}', not cdr", crate::names::text_escape(encoding)),
        ));
    }
    Ok(())
}

/// Streams `path` (an MCAP file) and calls `each(topic, message_index,
/// log_time_ns, decoded)` for every message on a topic of `wanted` (topic →
/// kind), in file order; `message_index` counts that topic's messages
/// (`counts`, carried from a split bag's earlier files). A wanted topic of
/// another type, a message that does not decode, a compressed chunk or a
/// truncated file is an error naming the file, the topic and the message.
pub fn stream_messages(
    path: &Path,
    wanted: &BTreeMap<String, TopicKind>,
    counts: &mut BTreeMap<String, usize>,
    mut each: impl FnMut(&str, usize, u64, Decoded) -> Result<()>,
) -> Result<()> {
    check_regular_file(path, "an MCAP bag")?;
    let io = |error| Error::Io {
        path: path.to_path_buf(),
        error,
    };
    let mut file = std::fs::File::open(path).map_err(io)?;
    let options = LinearReaderOptions::default().with_record_length_limit(MAX_RECORD_BYTES);
    let mut reader = LinearReader::new_with_options(options);
    let mut schemas: BTreeMap<u16, String> = BTreeMap::new();
    // channel id → (topic, kind) for wanted topics.
    let mut channels: BTreeMap<u16, (String, TopicKind)> = BTreeMap::new();
    let mut read_bytes: u64 = 0;
    // Bounded: every ReadRequest consumes file bytes or ends the loop.
    while let Some(event) = reader.next_event() {
        let event = event.map_err(|e| mcap_error(path, read_bytes, &e))?;
        match event {
            LinearReadEvent::ReadRequest(need) => {
                let buffer = reader.insert(need.clamp(1, 1 << 20));
                let got = file.read(buffer).map_err(io)?;
                reader.notify_read(got);
                if got == 0 {
                    return Err(Error::invalid(
                        path,
                        "",
                        format!(
                            "ends after {read_bytes} bytes inside a record: a truncated recording (`mcap recover` rebuilds its end)"
                        ),
                    ));
                }
                read_bytes += got as u64;
            }
            LinearReadEvent::Record { opcode, data } => {
                let record = mcap::parse_record(opcode, data).map_err(|e| mcap_error(path, read_bytes, &e))?;
                match record {
                    Record::Schema { header, .. } => {
                        schemas.insert(header.id, header.name);
                    }
                    Record::Channel(channel) => {
                        if let Some(kind) = wanted.get(&channel.topic) {
                            let type_name = schemas.get(&channel.schema_id).map_or("", String::as_str);
                            check_topic(path, &channel.topic, *kind, type_name, &channel.message_encoding)?;
                            channels.insert(channel.id, (channel.topic.clone(), *kind));
                        }
                    }
                    Record::Message { header, data } => {
                        if let Some((topic, kind)) = channels.get(&header.channel_id) {
                            let count = counts.entry(topic.clone()).or_insert(0);
                            let index = *count;
                            *count += 1;
                            let decoded = decode(path, topic, index, *kind, &data)?;
                            each(topic, index, header.log_time, decoded)?;
                        }
                    }
                    _ => {}
                }
            }
        }
    }
    Ok(())
}

/// The chunk compressions this build reads: mcap's zstd and lz4 decoders
/// (C code) come with the default features only, through the Rerun SDK,
/// which enables them; basecal itself asks for none.
const READABLE_CHUNKS: &str = if cfg!(feature = "rerun") {
    "uncompressed, zstd and lz4 chunks"
} else {
    "uncompressed chunks only (zstd and lz4 come with the default features)"
};

/// An mcap error as one line naming the file (compression named).
fn mcap_error(path: &Path, at_byte: u64, error: &mcap::McapError) -> Error {
    let message = match error {
        mcap::McapError::UnsupportedCompression(name) => format!(
            "a chunk is compressed with '{}': this build reads {} (`mcap decompress` writes an uncompressed copy)",
            crate::names::text_escape(name),
            READABLE_CHUNKS
        ),
        other => format!(
            "not a readable MCAP file (near byte {at_byte}): {}",
            crate::names::text_escape(&other.to_string())
        ),
    };
    Error::invalid(path, "", message)
}
