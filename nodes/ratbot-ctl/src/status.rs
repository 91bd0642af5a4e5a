//! `ratbot-ctl status`: one line about the running robot from the latest samples.
//!
//! Pure: [`Latest`] keeps what the topics last said (each sample with the local time it
//! arrived, in seconds on any monotonic clock the caller picks), and [`Latest::line`]
//! turns that into one line for a given `now`. The node part in `main.rs` only feeds it.
//!
//! Silence is judged by arrival time, not by the publishers' stamps: the robot's and the
//! laptop's clocks need not agree, and `/gait/state` is stamped with the gait's own time.
//! The stamps order the samples instead: a `/diagnostics` status older (by its stamp) than
//! the one kept for the same name does not replace it.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use ratbot_core::ControllerKind;
use ratbot_node::ratbot_msgs::builtin_interfaces::Time;
use ratbot_node::ratbot_msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus};
use ratbot_node::ratbot_msgs::geometry_msgs::Quaternion;

/// The `thing` of ratbot-record's status (`"<node>: recording"`), and its count key.
const RECORDING: &str = "recording";
const MESSAGES_KEY: &str = "messages";

/// A value and the local time (s) it arrived.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Seen<T> {
    at: f64,
    value: T,
}

/// The newest report of one `/diagnostics` status name.
#[derive(Debug, Clone, PartialEq)]
struct StatusSeen {
    at: f64,
    stamp: Time,
    level: u8,
    message: String,
    /// `messages` of a recorder's `recording` status, when it parses.
    recorded: Option<u64>,
}

/// What the topics last said.
#[derive(Debug, Clone, Default)]
pub struct Latest {
    stride_frequency: Option<Seen<f64>>,
    controller: Option<Seen<u8>>,
    roll_pitch: Option<Seen<Option<(f64, f64)>>>,
    /// node -> status name -> newest report.
    nodes: BTreeMap<String, BTreeMap<String, StatusSeen>>,
}

/// How [`Latest::line`] judges ages.
#[derive(Debug, Clone, PartialEq)]
pub struct Judge {
    /// A topic or node heard from longer ago than this (s) is silent; a non-OK status
    /// not repeated within it no longer counts.
    pub silent_after: f64,
    /// Nodes that must be there (ROS base names, e.g. `ratbot_gait`): one never heard
    /// from is reported.
    pub expect: Vec<String>,
    /// This tool's own node name: its statuses (if any) are not reported.
    pub own_name: String,
}

impl Latest {
    /// A `/gait/state`'s stride frequency (Hz, in effect).
    pub fn gait(&mut self, at: f64, stride_frequency: f64) {
        self.stride_frequency = Some(Seen {
            at,
            value: stride_frequency,
        });
    }

    /// A `/spine/state`'s controller code.
    pub fn spine(&mut self, at: f64, controller: u8) {
        self.controller = Some(Seen {
            at,
            value: controller,
        });
    }

    /// An `/imu/data` orientation (none when it is not a usable quaternion).
    pub fn imu(&mut self, at: f64, orientation: &Quaternion) {
        self.roll_pitch = Some(Seen {
            at,
            value: roll_pitch(orientation),
        });
    }

    /// One `/diagnostics` array. Status names are `"<node>: <thing>"`; a name without
    /// `": "` counts as a node of its own.
    pub fn diagnostics(&mut self, at: f64, array: &DiagnosticArray) {
        for s in &array.status {
            let node = node_of(&s.name).to_string();
            let kept = self.nodes.entry(node).or_default();
            if let Some(old) = kept.get(&s.name)
                && array.header.stamp < old.stamp
            {
                continue; // a late, older report of the same status
            }
            kept.insert(
                s.name.clone(),
                StatusSeen {
                    at,
                    stamp: array.header.stamp,
                    level: s.level,
                    message: s.message.clone(),
                    recorded: recorded_of(s),
                },
            );
        }
    }

    /// The status line at local time `now` (s, same clock as the samples).
    pub fn line(&self, now: f64, judge: &Judge) -> String {
        let age = |at: f64| (now - at).max(0.0);
        let silent = |at: f64| age(at) > judge.silent_after;
        let mut out = String::new();

        match self.stride_frequency {
            None => out.push_str("stride ? (no /gait/state)"),
            Some(s) if silent(s.at) => {
                let _ = write!(out, "stride ? (/gait/state silent {:.0} s)", age(s.at));
            }
            Some(s) => {
                let _ = write!(out, "stride {:.2} Hz", s.value);
            }
        }
        out.push_str(" | ");
        match self.controller {
            None => out.push_str("controller ? (no /spine/state)"),
            Some(s) if silent(s.at) => {
                let _ = write!(out, "controller ? (/spine/state silent {:.0} s)", age(s.at));
            }
            Some(s) => match ControllerKind::from_code(s.value) {
                Some(k) => out.push_str(k.name()),
                None => {
                    let _ = write!(out, "controller {} (unknown code)", s.value);
                }
            },
        }
        out.push_str(" | ");
        match self.roll_pitch {
            None => out.push_str("roll/pitch ? (no /imu/data)"),
            Some(s) if silent(s.at) => {
                let _ = write!(out, "roll/pitch ? (/imu/data silent {:.0} s)", age(s.at));
            }
            Some(Seen { value: None, .. }) => out.push_str("roll/pitch ? (bad orientation)"),
            Some(Seen {
                value: Some((r, p)),
                ..
            }) => {
                let _ = write!(
                    out,
                    "roll {:+.1} pitch {:+.1} deg",
                    r.to_degrees(),
                    p.to_degrees()
                );
            }
        }

        // Recorded messages: the sum over recorders heard from recently.
        let counts: Vec<u64> = self
            .nodes
            .iter()
            .filter(|(n, _)| **n != judge.own_name)
            .flat_map(|(_, st)| st.values())
            .filter(|s| !silent(s.at))
            .filter_map(|s| s.recorded)
            .collect();
        out.push_str(" | ");
        match counts.len() {
            0 => out.push_str("recorded ?"),
            1 => {
                let _ = write!(out, "recorded {}", counts[0]);
            }
            n => {
                let _ = write!(
                    out,
                    "recorded {} ({n} recorders)",
                    counts.iter().sum::<u64>()
                );
            }
        }

        // Nodes: OK, unhealthy (a fresh WARN/ERROR/STALE status), silent, or never heard.
        let mut ok = 0usize;
        let mut bad: Vec<String> = Vec::new();
        for (node, statuses) in &self.nodes {
            if *node == judge.own_name {
                continue;
            }
            let newest = statuses.values().map(|s| s.at).fold(f64::MIN, f64::max);
            if silent(newest) {
                bad.push(format!("{node} silent {:.0} s", age(newest)));
                continue;
            }
            let worst: Vec<&StatusSeen> = statuses
                .values()
                .filter(|s| !silent(s.at) && s.level != DiagnosticStatus::OK)
                .collect();
            if worst.is_empty() {
                ok += 1;
                continue;
            }
            let mut worst = worst;
            worst.sort_by_key(|s| std::cmp::Reverse(s.level));
            let first = worst[0];
            let mut text = format!("{node} {}", level_name(first.level));
            if !first.message.is_empty() {
                let _ = write!(text, " ({})", short(&first.message, 60));
            }
            if worst.len() > 1 {
                let _ = write!(text, " +{} more", worst.len() - 1);
            }
            bad.push(text);
        }
        for node in &judge.expect {
            if !self.nodes.contains_key(node) {
                bad.push(format!("{node} not heard from"));
            }
        }
        out.push_str(" | ");
        if bad.is_empty() {
            let _ = write!(out, "nodes ok: {ok}");
        } else {
            let _ = write!(out, "nodes ok: {ok}, unhealthy: {}", bad.join(", "));
        }
        out
    }
}

/// `"ratbot_gait: gait"` -> `ratbot_gait`.
fn node_of(name: &str) -> &str {
    name.split_once(": ").map_or(name, |(n, _)| n)
}

/// A recorder's message count: `messages` of a `"<node>: recording"` status.
fn recorded_of(s: &DiagnosticStatus) -> Option<u64> {
    let (_, thing) = s.name.split_once(": ")?;
    if thing != RECORDING {
        return None;
    }
    s.values
        .iter()
        .find(|kv| kv.key == MESSAGES_KEY)
        .and_then(|kv| kv.value.trim().parse().ok())
}

fn level_name(level: u8) -> String {
    match level {
        DiagnosticStatus::OK => "OK".into(),
        DiagnosticStatus::WARN => "WARN".into(),
        DiagnosticStatus::ERROR => "ERROR".into(),
        DiagnosticStatus::STALE => "STALE".into(),
        other => format!("level {other}"),
    }
}

/// At most `max` characters of `s` (on a char boundary), `...` when cut.
fn short(s: &str, max: usize) -> String {
    match s.char_indices().nth(max) {
        None => s.to_string(),
        Some((i, _)) => format!("{}...", &s[..i]),
    }
}

/// Roll and pitch (rad, REP-103, intrinsic z-y-x as tf2's getRPY) of a quaternion,
/// normalized first; none for a zero or non-finite one.
pub fn roll_pitch(q: &Quaternion) -> Option<(f64, f64)> {
    let n = (q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt();
    if !(n.is_finite() && n > 1e-9) {
        return None;
    }
    let (x, y, z, w) = (q.x / n, q.y / n, q.z / n, q.w / n);
    let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
    Some((roll, pitch))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ratbot_node::ratbot_msgs::diagnostic_msgs::KeyValue;
    use ratbot_node::ratbot_msgs::std_msgs::Header;

    fn judge() -> Judge {
        Judge {
            silent_after: 3.0,
            expect: Vec::new(),
            own_name: "ratbot_ctl".into(),
        }
    }

    /// name, level, message, key/values.
    type Row<'a> = (&'a str, u8, &'a str, &'a [(&'a str, &'a str)]);

    fn array(stamp_s: i32, statuses: &[Row]) -> DiagnosticArray {
        DiagnosticArray {
            header: Header {
                stamp: Time {
                    sec: stamp_s,
                    nanosec: 0,
                },
                frame_id: String::new(),
            },
            status: statuses
                .iter()
                .map(|(name, level, message, values)| DiagnosticStatus {
                    level: *level,
                    name: (*name).into(),
                    message: (*message).into(),
                    hardware_id: String::new(),
                    values: values
                        .iter()
                        .map(|(k, v)| KeyValue {
                            key: (*k).into(),
                            value: (*v).into(),
                        })
                        .collect(),
                })
                .collect(),
        }
    }

    /// A rotation of `angle` rad about the unit axis (x, y, z).
    fn about(x: f64, y: f64, z: f64, angle: f64) -> Quaternion {
        let s = (angle / 2.0).sin();
        Quaternion {
            x: x * s,
            y: y * s,
            z: z * s,
            w: (angle / 2.0).cos(),
        }
    }

    fn healthy() -> Latest {
        let mut l = Latest::default();
        l.gait(10.0, 1.3);
        l.spine(10.0, 2);
        l.imu(10.0, &about(1.0, 0.0, 0.0, 2f64.to_radians()));
        l.diagnostics(10.0, &array(100, &[("ratbot_gait: gait", 0, "ok", &[])]));
        l.diagnostics(10.0, &array(100, &[("ratbot_spine: spine", 0, "ok", &[])]));
        l.diagnostics(
            10.0,
            &array(
                100,
                &[(
                    "ratbot_record: recording",
                    0,
                    "writing",
                    &[("messages", "1234"), ("dropped", "0")],
                )],
            ),
        );
        l
    }

    #[test]
    fn a_healthy_graph_in_one_line() {
        assert_eq!(
            healthy().line(11.0, &judge()),
            "stride 1.30 Hz | balance-spine | roll +2.0 pitch +0.0 deg | recorded 1234 | nodes ok: 3"
        );
    }

    #[test]
    fn nothing_heard_yet_says_so() {
        let j = Judge {
            expect: vec!["ratbot_gait".into()],
            ..judge()
        };
        assert_eq!(
            Latest::default().line(0.0, &j),
            "stride ? (no /gait/state) | controller ? (no /spine/state) | roll/pitch ? (no /imu/data) | recorded ? | nodes ok: 0, unhealthy: ratbot_gait not heard from"
        );
    }

    #[test]
    fn a_node_gone_quiet_is_silent_and_its_topics_too() {
        let mut l = healthy();
        // Everything but the gait goes on.
        l.spine(20.0, 0);
        l.imu(20.0, &about(0.0, 1.0, 0.0, -5f64.to_radians()));
        l.diagnostics(20.0, &array(110, &[("ratbot_spine: spine", 0, "ok", &[])]));
        l.diagnostics(
            20.0,
            &array(
                110,
                &[("ratbot_record: recording", 0, "", &[("messages", "5000")])],
            ),
        );
        let line = l.line(20.5, &judge());
        assert_eq!(
            line,
            "stride ? (/gait/state silent 10 s) | non-spine | roll +0.0 pitch -5.0 deg | recorded 5000 | nodes ok: 2, unhealthy: ratbot_gait silent 10 s"
        );
    }

    #[test]
    fn warn_error_and_stale_statuses_are_named_with_the_worst_first() {
        let mut l = healthy();
        l.diagnostics(
            10.5,
            &array(
                101,
                &[
                    ("ratbot_mock: imu", 1, "imu dropout", &[]),
                    ("ratbot_mock: servos", 2, "servo 3 silent", &[]),
                ],
            ),
        );
        l.diagnostics(10.5, &array(101, &[("ratbot_gait: lease", 3, "", &[])]));
        let line = l.line(11.0, &judge());
        assert!(
            line.ends_with(
                "nodes ok: 2, unhealthy: ratbot_gait STALE, ratbot_mock ERROR (servo 3 silent) +1 more"
            ),
            "{line}"
        );
        // Not repeated within silent_after: old news, the node (still talking) is OK.
        l.diagnostics(14.0, &array(104, &[("ratbot_mock: rate", 0, "", &[])]));
        l.diagnostics(14.0, &array(104, &[("ratbot_gait: gait", 0, "", &[])]));
        l.diagnostics(14.0, &array(104, &[("ratbot_spine: spine", 0, "", &[])]));
        l.diagnostics(
            14.0,
            &array(104, &[("ratbot_record: recording", 0, "", &[])]),
        );
        let line = l.line(14.0, &judge());
        assert!(line.ends_with("nodes ok: 4"), "{line}");
    }

    #[test]
    fn an_error_replaced_by_ok_clears_but_an_older_stamp_does_not_overwrite() {
        let mut l = healthy();
        l.diagnostics(10.2, &array(102, &[("ratbot_gait: gait", 2, "bad", &[])]));
        // Arrives later but was stamped earlier: ignored.
        l.diagnostics(10.3, &array(99, &[("ratbot_gait: gait", 0, "ok", &[])]));
        assert!(
            l.line(10.5, &judge()).contains("ratbot_gait ERROR (bad)"),
            "{}",
            l.line(10.5, &judge())
        );
        l.diagnostics(10.4, &array(103, &[("ratbot_gait: gait", 0, "ok", &[])]));
        assert!(l.line(10.5, &judge()).ends_with("nodes ok: 3"));
    }

    #[test]
    fn recorder_counts_are_summed_and_bad_values_ignored() {
        let mut l = healthy();
        l.diagnostics(
            10.0,
            &array(
                100,
                &[("laptop_rec: recording", 0, "", &[("messages", "16")])],
            ),
        );
        assert!(
            l.line(10.0, &judge())
                .contains("| recorded 1250 (2 recorders) |")
        );
        let mut l = Latest::default();
        l.diagnostics(
            0.0,
            &array(
                0,
                &[
                    ("rec: recording", 0, "", &[("messages", "-3")]),
                    ("other: thing", 0, "", &[("messages", "7")]),
                ],
            ),
        );
        assert!(l.line(0.0, &judge()).contains("| recorded ? |"));
    }

    #[test]
    fn own_statuses_unknown_levels_and_codes_and_odd_names() {
        let mut l = Latest::default();
        l.spine(0.0, 200);
        l.diagnostics(0.0, &array(0, &[("ratbot_ctl: x", 2, "mine", &[])]));
        l.diagnostics(
            0.0,
            &array(0, &[("no separator", 9, &"m".repeat(100), &[])]),
        );
        let line = l.line(0.0, &judge());
        assert!(line.contains("| controller 200 (unknown code) |"), "{line}");
        assert!(!line.contains("ratbot_ctl"), "{line}");
        assert!(
            line.ends_with(&format!(
                "nodes ok: 0, unhealthy: no separator level 9 ({}...)",
                "m".repeat(60)
            )),
            "{line}"
        );
    }

    #[test]
    fn roll_and_pitch_follow_rep_103_and_refuse_bad_quaternions() {
        let (r, p) = roll_pitch(&about(1.0, 0.0, 0.0, 0.3)).unwrap_or((9.0, 9.0));
        assert!((r - 0.3).abs() < 1e-12 && p.abs() < 1e-12);
        let (r, p) = roll_pitch(&about(0.0, 1.0, 0.0, -0.2)).unwrap_or((9.0, 9.0));
        assert!(r.abs() < 1e-12 && (p + 0.2).abs() < 1e-12);
        // Not normalized: same angles.
        let q = about(1.0, 0.0, 0.0, 0.3);
        let q2 = Quaternion {
            x: q.x * 2.0,
            y: q.y * 2.0,
            z: q.z * 2.0,
            w: q.w * 2.0,
        };
        let (r, _) = roll_pitch(&q2).unwrap_or((9.0, 9.0));
        assert!((r - 0.3).abs() < 1e-12);
        assert_eq!(
            roll_pitch(&Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 0.0
            }),
            None
        );
        assert_eq!(
            roll_pitch(&Quaternion {
                x: f64::NAN,
                y: 0.0,
                z: 0.0,
                w: 1.0
            }),
            None
        );
        let mut l = Latest::default();
        l.imu(
            0.0,
            &Quaternion {
                x: f64::INFINITY,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
        );
        assert!(
            l.line(0.0, &judge())
                .contains("roll/pitch ? (bad orientation)")
        );
    }
}
