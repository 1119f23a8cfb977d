//! The only rusqlite boundary: a rosbag2 SQLite file (`.db3`, storage
//! `sqlite3`) opened read-only and immutable (no lock, no journal, no
//! `-wal`/`-shm` file created: a bag on a read-only medium reads), its
//! `topics` table checked against the wanted topics, and its `messages`
//! rows of those topics streamed in timestamp order by one prepared
//! statement (one row in memory at a time), each decoded from CDR like the
//! MCAP reader's ([`super::read::decode`]).
//!
//! The columns read are those every rosbag2 schema version has (Foxy to
//! Jazzy and later): `topics(id, name, type, serialization_format)` and
//! `messages(topic_id, timestamp, data)`; `offered_qos_profiles`,
//! `type_description_hash` and the `schema`, `metadata` and
//! `message_definitions` tables are not needed.

use std::collections::BTreeMap;
use std::path::Path;

use rusqlite::types::ValueRef;
use rusqlite::{Connection, OpenFlags};

use super::read::{Decoded, TopicKind, check_regular_file, check_topic, decode};
use crate::error::{Error, Result};

/// Largest value (a message's `data` blob, a topic's name) basecal lets
/// SQLite hand it, bytes: a joint state is about 200 B; a longer blob is
/// refused by SQLite itself (`SQLITE_LIMIT_LENGTH`) before it is read.
pub const MAX_MESSAGE_BYTES: usize = 16 << 20;

/// Most topics a bag's `topics` table may list.
const MAX_TOPICS: usize = 100_000;

/// A `file:` URI for `path` with `mode=ro&immutable=1`, every byte outside
/// the URI's unreserved set (and `/`) percent-encoded.
fn immutable_uri(path: &Path) -> String {
    use std::os::unix::ffi::OsStrExt as _;
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let mut uri = String::from("file:");
    for &byte in absolute.as_os_str().as_bytes() {
        if byte.is_ascii_alphanumeric() || b"/-._~".contains(&byte) {
            uri.push(byte as char);
        } else {
            uri.push_str(&format!("%{byte:02X}"));
        }
    }
    uri + "?mode=ro&immutable=1"
}

/// An SQLite error as one line naming the file.
fn sqlite_error(path: &Path, error: &rusqlite::Error) -> Error {
    let text = crate::names::text_escape(&error.to_string());
    let message = match error.sqlite_error_code() {
        Some(rusqlite::ErrorCode::NotADatabase) => format!("not an SQLite database ({text})"),
        Some(rusqlite::ErrorCode::DatabaseCorrupt) => {
            format!("a damaged or truncated SQLite file ({text})")
        }
        Some(rusqlite::ErrorCode::TooBig) => {
            format!("holds a value longer than {MAX_MESSAGE_BYTES} bytes ({text})")
        }
        _ => format!("not a readable SQLite bag ({text})"),
    };
    Error::invalid(path, "", message)
}

/// The file opened read-only and immutable, with the value length capped.
fn open(path: &Path) -> Result<Connection> {
    check_regular_file(path, "an SQLite bag")?;
    // A recorder that is still writing, or stopped without closing the
    // database, leaves messages in the write-ahead log, which an immutable
    // open would silently skip.
    let mut wal = path.as_os_str().to_owned();
    wal.push("-wal");
    if std::fs::metadata(&wal).is_ok_and(|m| m.len() > 0) {
        return Err(Error::invalid(
            path,
            "",
            "has a write-ahead log beside it (-wal): the recording is still open or was not closed; basecal reads closed bags (`sqlite3 FILE 'PRAGMA wal_checkpoint'` merges the log into the file)",
        ));
    }
    let flags = OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_URI | OpenFlags::SQLITE_OPEN_NO_MUTEX;
    let connection = Connection::open_with_flags(immutable_uri(path), flags).map_err(|e| sqlite_error(path, &e))?;
    connection
        .set_limit(rusqlite::limits::Limit::SQLITE_LIMIT_LENGTH, MAX_MESSAGE_BYTES as i32)
        .map_err(|e| sqlite_error(path, &e))?;
    Ok(connection)
}

/// Whether the database has a table `name` (`sqlite_master`).
fn has_table(path: &Path, connection: &Connection, name: &str) -> Result<bool> {
    connection
        .query_row(
            "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name = ?1",
            [name],
            |row| row.get::<_, i64>(0),
        )
        .map(|n| n > 0)
        .map_err(|e| sqlite_error(path, &e))
}

/// A text column of a `topics` row, or an error naming the row and column.
fn text_column(path: &Path, row: &rusqlite::Row<'_>, column: usize, name: &str, id: i64) -> Result<String> {
    match row.get_ref(column).map_err(|e| sqlite_error(path, &e))? {
        ValueRef::Text(bytes) => Ok(String::from_utf8_lossy(bytes).into_owned()),
        other => Err(Error::invalid(
            path,
            format!("topics (id {id}).{name}"),
            format!("is {:?}, not text", other.data_type()),
        )),
    }
}

/// Streams `path` (a rosbag2 `.db3` file) and calls `each(topic,
/// message_index, timestamp_ns, decoded)` for every message on a topic of
/// `wanted`, in timestamp order (ties in row order); `message_index` counts
/// that topic's messages (`counts`, carried from a split bag's earlier
/// files). A file that is not an SQLite database, lacks the `topics` or
/// `messages` table, has a wanted topic of another type, a row that is not
/// an integer timestamp and a blob, or a message that does not decode is an
/// error naming the file (and the topic and message); so is a file without
/// any message.
pub fn stream_messages(
    path: &Path,
    wanted: &BTreeMap<String, TopicKind>,
    counts: &mut BTreeMap<String, usize>,
    mut each: impl FnMut(&str, usize, u64, Decoded) -> Result<()>,
) -> Result<()> {
    let connection = open(path)?;
    for table in ["topics", "messages"] {
        if !has_table(path, &connection, table)? {
            return Err(Error::invalid(
                path,
                "",
                format!("has no '{table}' table: not a rosbag2 SQLite bag"),
            ));
        }
    }
    let topics = wanted_topics(path, &connection, wanted)?;
    if topics.is_empty() {
        return check_not_empty(path, &connection);
    }
    // The ids are the database's own integers, not user text: listed inline.
    let ids = topics.keys().map(i64::to_string).collect::<Vec<_>>().join(", ");
    let mut statement = connection
        .prepare(&format!(
            "SELECT topic_id, timestamp, data FROM messages WHERE topic_id IN ({ids}) ORDER BY timestamp, id"
        ))
        .map_err(|e| sqlite_error(path, &e))?;
    let mut rows = statement.query([]).map_err(|e| sqlite_error(path, &e))?;
    let mut read = 0_usize;
    // Bounded: one step per row of a finite table.
    while let Some(row) = rows.next().map_err(|e| sqlite_error(path, &e))? {
        read += 1;
        let topic_id = match row.get_ref(0).map_err(|e| sqlite_error(path, &e))? {
            ValueRef::Integer(id) => id,
            other => {
                return Err(Error::invalid(
                    path,
                    "messages.topic_id",
                    format!("is {:?}, not an integer", other.data_type()),
                ));
            }
        };
        let Some((topic, kind)) = topics.get(&topic_id) else {
            continue;
        };
        let count = counts.entry(topic.clone()).or_insert(0);
        let index = *count;
        *count += 1;
        let field = || format!("topic '{}' message {index}", crate::names::text_escape(topic));
        let timestamp_ns = timestamp_ns(path, row, &field)?;
        let decoded = match row.get_ref(2).map_err(|e| sqlite_error(path, &e))? {
            ValueRef::Blob(data) => decode(path, topic, index, *kind, data)?,
            other => {
                return Err(Error::invalid(
                    path,
                    field(),
                    format!("data is {:?}, not a blob (CDR bytes)", other.data_type()),
                ));
            }
        };
        each(topic, index, timestamp_ns, decoded)?;
    }
    if read == 0 {
        return check_not_empty(path, &connection);
    }
    Ok(())
}

/// Topic id → (topic, kind) of the `topics` table's rows on a topic of
/// `wanted`, each checked against its kind; at most [`MAX_TOPICS`] rows.
fn wanted_topics(
    path: &Path,
    connection: &Connection,
    wanted: &BTreeMap<String, TopicKind>,
) -> Result<BTreeMap<i64, (String, TopicKind)>> {
    let mut topics: BTreeMap<i64, (String, TopicKind)> = BTreeMap::new();
    let mut statement = connection
        .prepare("SELECT id, name, type, serialization_format FROM topics ORDER BY id")
        .map_err(|e| sqlite_error(path, &e))?;
    let mut rows = statement.query([]).map_err(|e| sqlite_error(path, &e))?;
    let mut listed = 0_usize;
    // Bounded: at most MAX_TOPICS rows are read.
    while let Some(row) = rows.next().map_err(|e| sqlite_error(path, &e))? {
        listed += 1;
        if listed > MAX_TOPICS {
            return Err(Error::invalid(
                path,
                "topics",
                format!("lists more than {MAX_TOPICS} topics"),
            ));
        }
        let id: i64 = row.get(0).map_err(|e| sqlite_error(path, &e))?;
        let name = text_column(path, row, 1, "name", id)?;
        let Some(kind) = wanted.get(&name) else {
            continue;
        };
        let type_name = text_column(path, row, 2, "type", id)?;
        let encoding = text_column(path, row, 3, "serialization_format", id)?;
        check_topic(path, &name, *kind, &type_name, &encoding)?;
        topics.insert(id, (name, *kind));
    }
    Ok(topics)
}

/// A `messages` row's `timestamp`, ns: a non-negative integer (`field`
/// names the message in an error).
fn timestamp_ns(path: &Path, row: &rusqlite::Row<'_>, field: &dyn Fn() -> String) -> Result<u64> {
    match row.get_ref(1).map_err(|e| sqlite_error(path, &e))? {
        ValueRef::Integer(t) if t >= 0 => Ok(t as u64),
        ValueRef::Integer(t) => Err(Error::invalid(path, field(), format!("timestamp {t} ns is negative"))),
        other => Err(Error::invalid(
            path,
            field(),
            format!("timestamp is {:?}, not an integer (ns)", other.data_type()),
        )),
    }
}

/// An error if the `messages` table has no row at all (an empty recording);
/// otherwise Ok (the import names the wanted topics it did not find).
fn check_not_empty(path: &Path, connection: &Connection) -> Result<()> {
    let any: i64 = connection
        .query_row("SELECT EXISTS (SELECT 1 FROM messages)", [], |row| row.get(0))
        .map_err(|e| sqlite_error(path, &e))?;
    if any == 0 {
        return Err(Error::invalid(path, "messages", "has no message: an empty recording"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_uri_escapes_what_a_uri_reserves() {
        let uri = immutable_uri(Path::new("/bags/a b?#%.db3"));
        assert_eq!(uri, "file:/bags/a%20b%3F%23%25.db3?mode=ro&immutable=1");
    }
}
