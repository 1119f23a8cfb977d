//! The two ROS 2 messages a calibration bag carries, in CDR (XCDR1, the
//! encoding rosbag2 records): `sensor_msgs/msg/JointState` and
//! `std_msgs/msg/UInt32`. A 4-byte encapsulation header (representation
//! `00 00` big endian, `00 01` little endian, two option bytes), then the
//! fields, each primitive aligned to its size relative to the payload start
//! (after the header); strings are a `uint32` length counting the closing NUL,
//! sequences a `uint32` count. Every length is checked against the bytes
//! left before anything is allocated.

use crate::problem::Problem;

/// The ROS type name of a joint-state topic.
pub const JOINT_STATE_TYPE: &str = "sensor_msgs/msg/JointState";
/// The ROS type name of the contact marker topic.
pub const UINT32_TYPE: &str = "std_msgs/msg/UInt32";

/// `sensor_msgs/msg/JointState` as rosbag2 stores its definition (`ros2msg`,
/// dependencies after a separator line).
pub const JOINT_STATE_DEFINITION: &str = "std_msgs/Header header\n\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n\n================================================================================\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n\n================================================================================\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";
/// `std_msgs/msg/UInt32`'s definition.
pub const UINT32_DEFINITION: &str = "uint32 data\n";

/// Most joints one joint-state message may name.
pub const MAX_JOINTS: usize = 4096;

/// A decoded `sensor_msgs/msg/JointState` (velocity and effort checked, not kept).
#[derive(Debug, Clone, PartialEq)]
pub struct JointState {
    /// `header.stamp`, ns since the epoch (or since the episode's start for the twin).
    pub stamp_ns: i64,
    /// `header.frame_id`.
    pub frame_id: String,
    /// Joint names.
    pub name: Vec<String>,
    /// Joint positions, rad or m, one per name.
    pub position: Vec<f64>,
}

/// A CDR reader over one message's bytes.
struct Reader<'a> {
    payload: &'a [u8],
    at: usize,
    little: bool,
}

impl<'a> Reader<'a> {
    fn new(bytes: &'a [u8]) -> Result<Reader<'a>, String> {
        if bytes.len() < 4 {
            return Err(format!(
                "{} bytes: shorter than the 4-byte CDR encapsulation header",
                bytes.len()
            ));
        }
        let little = match (bytes[0], bytes[1]) {
            (0, 0) => false,
            (0, 1) => true,
            (a, b) => {
                return Err(format!(
                    "encapsulation {a:02x} {b:02x} is not plain CDR (00 00 or 00 01)"
                ));
            }
        };
        Ok(Reader {
            payload: &bytes[4..],
            at: 0,
            little,
        })
    }

    fn left(&self) -> usize {
        self.payload.len() - self.at
    }

    fn align(&mut self, size: usize) -> Result<(), String> {
        let aligned = self.at.div_ceil(size) * size;
        if aligned > self.payload.len() {
            return Err(self.short(aligned - self.at));
        }
        self.at = aligned;
        Ok(())
    }

    fn short(&self, need: usize) -> String {
        format!(
            "ends early: {need} bytes needed at payload byte {}, {} left",
            self.at,
            self.left()
        )
    }

    fn take<const N: usize>(&mut self) -> Result<[u8; N], String> {
        self.align(N)?;
        if self.left() < N {
            return Err(self.short(N));
        }
        let mut out = [0u8; N];
        out.copy_from_slice(&self.payload[self.at..self.at + N]);
        self.at += N;
        if self.little {
            Ok(out)
        } else {
            out.reverse();
            Ok(out)
        }
    }

    fn u32(&mut self) -> Result<u32, String> {
        self.take::<4>().map(u32::from_le_bytes)
    }

    fn i32(&mut self) -> Result<i32, String> {
        self.take::<4>().map(i32::from_le_bytes)
    }

    fn f64(&mut self) -> Result<f64, String> {
        self.take::<8>().map(f64::from_le_bytes)
    }

    fn string(&mut self, what: &str) -> Result<String, String> {
        let length = self.u32()? as usize;
        if length > self.left() {
            return Err(format!(
                "{what}: string length {length} is more than the {} bytes left",
                self.left()
            ));
        }
        if length == 0 {
            return Err(format!("{what}: string length 0 (CDR counts the closing NUL)"));
        }
        let bytes = &self.payload[self.at..self.at + length];
        self.at += length;
        if bytes[length - 1] != 0 {
            return Err(format!("{what}: string does not end in NUL"));
        }
        String::from_utf8(bytes[..length - 1].to_vec()).map_err(|_| format!("{what}: string is not UTF-8"))
    }

    /// A sequence count whose elements take at least `min_bytes` each.
    fn count(&mut self, what: &str, min_bytes: usize) -> Result<usize, String> {
        let count = self.u32()? as usize;
        if count > MAX_JOINTS {
            return Err(format!("{what}: {count} elements, more than {MAX_JOINTS}"));
        }
        if count.saturating_mul(min_bytes) > self.left() {
            return Err(format!(
                "{what}: sequence length {count} needs more than the {} bytes left",
                self.left()
            ));
        }
        Ok(count)
    }

    fn f64s(&mut self, what: &str) -> Result<Vec<f64>, String> {
        let count = self.count(what, 8)?;
        let mut values = Vec::with_capacity(count);
        for _ in 0..count {
            values.push(self.f64()?);
        }
        Ok(values)
    }
}

/// Decodes a CDR `sensor_msgs/msg/JointState`; the problem is one line.
pub fn decode_joint_state(bytes: &[u8]) -> Result<JointState, Problem> {
    let mut r = Reader::new(bytes)?;
    let sec = r.i32()?;
    let nanosec = r.u32()?;
    let frame_id = r.string("header.frame_id")?;
    let names = r.count("name", 5)?;
    let mut name = Vec::with_capacity(names);
    for _ in 0..names {
        name.push(r.string("name")?);
    }
    let position = r.f64s("position")?;
    let velocity = r.f64s("velocity")?;
    let effort = r.f64s("effort")?;
    if position.len() != name.len() {
        return Err(format!("{} names but {} positions", name.len(), position.len()).into());
    }
    for (what, values) in [("velocity", &velocity), ("effort", &effort)] {
        if !values.is_empty() && values.len() != name.len() {
            return Err(format!("{} names but {} {what} values", name.len(), values.len()).into());
        }
    }
    Ok(JointState {
        stamp_ns: i64::from(sec) * 1_000_000_000 + i64::from(nanosec),
        frame_id,
        name,
        position,
    })
}

/// Decodes a CDR `std_msgs/msg/UInt32`.
pub fn decode_uint32(bytes: &[u8]) -> Result<u32, Problem> {
    Ok(Reader::new(bytes)?.u32()?)
}

/// A little-endian CDR writer.
struct Writer {
    bytes: Vec<u8>,
}

impl Writer {
    fn new() -> Writer {
        Writer {
            bytes: vec![0, 1, 0, 0],
        }
    }

    fn align(&mut self, size: usize) {
        while !(self.bytes.len() - 4).is_multiple_of(size) {
            self.bytes.push(0);
        }
    }

    fn u32(&mut self, value: u32) {
        self.align(4);
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }

    fn f64(&mut self, value: f64) {
        self.align(8);
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }

    fn string(&mut self, text: &str) {
        self.u32(text.len() as u32 + 1);
        self.bytes.extend_from_slice(text.as_bytes());
        self.bytes.push(0);
    }
}

/// Encodes a `sensor_msgs/msg/JointState` (no velocity, no effort) as little-endian CDR.
pub fn encode_joint_state(stamp_ns: i64, frame_id: &str, name: &[&str], position: &[f64]) -> Vec<u8> {
    let mut w = Writer::new();
    let sec = stamp_ns.div_euclid(1_000_000_000);
    let nanosec = stamp_ns.rem_euclid(1_000_000_000);
    w.u32(sec as i32 as u32);
    w.u32(nanosec as u32);
    w.string(frame_id);
    w.u32(name.len() as u32);
    for n in name {
        w.string(n);
    }
    w.u32(position.len() as u32);
    for p in position {
        w.f64(*p);
    }
    w.u32(0);
    w.u32(0);
    w.bytes
}

/// Encodes a `std_msgs/msg/UInt32` as little-endian CDR.
pub fn encode_uint32(value: u32) -> Vec<u8> {
    let mut w = Writer::new();
    w.u32(value);
    w.bytes
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_state_round_trips() {
        let bytes = encode_joint_state(1_500_000_123, "base", &["a", "bc"], &[0.5, -2.0]);
        let state = decode_joint_state(&bytes).unwrap();
        assert_eq!(state.name, vec!["a", "bc"]);
        assert_eq!(state.position, vec![0.5, -2.0]);
        assert_eq!(state.stamp_ns, 1_500_000_123);
        assert_eq!(state.frame_id, "base");
    }

    #[test]
    fn a_huge_length_is_refused_before_allocation() {
        let mut bytes = encode_joint_state(0, "", &["a"], &[1.0]);
        // name's count sits after the header: stamp (8) + frame_id (4 + 1) → at 16 after padding.
        bytes[4 + 16..4 + 20].copy_from_slice(&u32::MAX.to_le_bytes());
        let error = decode_joint_state(&bytes).unwrap_err();
        assert!(error.message.contains("name"), "{error}");
    }
}
