//! `/diagnostics` publishing: `diagnostic_msgs/DiagnosticArray` with `"<node>: <thing>"` names.

use ratbot_msgs::{
    diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue},
    std_msgs::Header,
};

use crate::{bounded::truncate, error::Result, pubsub::TypedPublisher};

/// The ROS topic diagnostics go to (what `rqt_robot_monitor` / Foxglove read).
pub const TOPIC: &str = "/diagnostics";

/// At most this many statuses go in one `DiagnosticArray` (the rest are dropped).
pub const MAX_STATUSES: usize = 8;
/// At most this many key/values per status (the rest are dropped, and a `dropped_values`
/// value says how many).
pub const MAX_VALUES: usize = 16;
/// Longest status message, bytes (cut with a note of the length).
pub const MAX_MESSAGE_BYTES: usize = 512;
/// Longest status name or hardware id, bytes.
pub const MAX_FIELD_BYTES: usize = 128;
/// Longest key, bytes.
pub const MAX_KEY_BYTES: usize = 64;
/// Longest value, bytes (room for a [`crate::bounded::summarize`] summary).
pub const MAX_VALUE_BYTES: usize = 256;
/// What the limits above add up to: no `/diagnostics` message of ours serializes to more
/// (checked by a test with every field at its limit).
pub const MAX_ARRAY_BYTES: usize = 56 * 1024;

/// Severity of a status.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    /// Working as intended.
    Ok,
    /// Degraded.
    Warn,
    /// Not working.
    Error,
    /// No recent information.
    Stale,
}

impl Level {
    /// The `DiagnosticStatus.level` byte.
    pub fn as_byte(self) -> u8 {
        match self {
            Level::Ok => DiagnosticStatus::OK,
            Level::Warn => DiagnosticStatus::WARN,
            Level::Error => DiagnosticStatus::ERROR,
            Level::Stale => DiagnosticStatus::STALE,
        }
    }
}

/// One status line about one thing a node watches.
#[derive(Debug, Clone, PartialEq)]
pub struct Status {
    /// Severity.
    pub level: Level,
    /// What it is about, e.g. `imu rate`; published as `"<node>: <thing>"`.
    pub thing: String,
    /// Short human-readable summary.
    pub message: String,
    /// Key/value details.
    pub values: Vec<(String, String)>,
}

impl Status {
    /// A status with the given level.
    pub fn new(level: Level, thing: &str, message: &str) -> Self {
        Self {
            level,
            thing: thing.to_string(),
            message: message.to_string(),
            values: Vec::new(),
        }
    }
    /// An OK status.
    pub fn ok(thing: &str, message: &str) -> Self {
        Self::new(Level::Ok, thing, message)
    }
    /// A WARN status.
    pub fn warn(thing: &str, message: &str) -> Self {
        Self::new(Level::Warn, thing, message)
    }
    /// An ERROR status.
    pub fn error(thing: &str, message: &str) -> Self {
        Self::new(Level::Error, thing, message)
    }
    /// Adds a key/value detail.
    pub fn kv(mut self, key: &str, value: impl std::fmt::Display) -> Self {
        self.values.push((key.to_string(), value.to_string()));
        self
    }
}

/// Publishes a node's statuses on `/diagnostics`.
pub struct Diagnostics {
    publisher: TypedPublisher<DiagnosticArray>,
    node_name: String,
    hardware_id: String,
}

impl Diagnostics {
    pub(crate) fn new(publisher: TypedPublisher<DiagnosticArray>, node_name: &str) -> Self {
        Self {
            publisher,
            node_name: node_name.to_string(),
            hardware_id: String::new(),
        }
    }
    /// Sets `hardware_id` of every status (default empty).
    pub fn with_hardware_id(mut self, id: &str) -> Self {
        self.hardware_id = id.to_string();
        self
    }
    /// Builds the message for these statuses (stamped now), each field cut to the limits
    /// above, so the message is at most [`MAX_ARRAY_BYTES`] whatever the statuses hold.
    pub fn message(&self, statuses: impl IntoIterator<Item = Status>) -> DiagnosticArray {
        bounded_array(&self.node_name, &self.hardware_id, statuses)
    }
    /// Publishes these statuses as one `DiagnosticArray`.
    pub fn publish(&self, statuses: impl IntoIterator<Item = Status>) -> Result<()> {
        self.publisher.publish(self.message(statuses))
    }
}

/// The `DiagnosticArray` of `statuses` (stamped now) under the size limits above.
fn bounded_array(
    node_name: &str,
    hardware_id: &str,
    statuses: impl IntoIterator<Item = Status>,
) -> DiagnosticArray {
    DiagnosticArray {
        header: Header {
            stamp: crate::clock::stamp_now(),
            frame_id: String::new(),
        },
        status: statuses
            .into_iter()
            .take(MAX_STATUSES)
            .map(|s| {
                let dropped = s.values.len().saturating_sub(MAX_VALUES);
                let mut values: Vec<KeyValue> = s
                    .values
                    .into_iter()
                    .take(if dropped > 0 {
                        MAX_VALUES - 1
                    } else {
                        MAX_VALUES
                    })
                    .map(|(key, value)| KeyValue {
                        key: truncate(&key, MAX_KEY_BYTES),
                        value: truncate(&value, MAX_VALUE_BYTES),
                    })
                    .collect();
                if dropped > 0 {
                    values.push(KeyValue {
                        key: "dropped_values".into(),
                        value: (dropped + 1).to_string(),
                    });
                }
                DiagnosticStatus {
                    level: s.level.as_byte(),
                    name: truncate(&format!("{}: {}", node_name, s.thing), MAX_FIELD_BYTES),
                    message: truncate(&s.message, MAX_MESSAGE_BYTES),
                    hardware_id: truncate(hardware_id, MAX_FIELD_BYTES),
                    values,
                }
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_status_array_stays_under_its_stated_size() {
        let huge = "x".repeat(1_000_000);
        let status = || {
            let mut s = Status::error(&huge, &huge);
            for i in 0..1000 {
                s = s.kv(&format!("{i}{huge}"), &huge);
            }
            s
        };
        let a = bounded_array(&huge, &huge, (0..100).map(|_| status()));
        assert_eq!(a.status.len(), MAX_STATUSES);
        assert_eq!(a.status[0].values.len(), MAX_VALUES);
        assert_eq!(a.status[0].values[MAX_VALUES - 1].key, "dropped_values");
        assert_eq!(a.status[0].values[MAX_VALUES - 1].value, "985");
        let n = ratbot_msgs::cdr::to_cdr(&a).expect("serializes").len();
        assert!(n <= MAX_ARRAY_BYTES, "{n} bytes");
        assert!(
            n > MAX_ARRAY_BYTES / 2,
            "the stated bound is close: {n} bytes"
        );
        // An ordinary status is untouched.
        let a = bounded_array("gait", "", [Status::ok("gait", "running").kv("phase", 0.5)]);
        assert_eq!(a.status[0].name, "gait: gait");
        assert_eq!(a.status[0].values[0].value, "0.5");
    }
}
