//! Which DDS topic each RTPS datagram on a link carries, from the datagrams alone (no
//! participant): the SEDP publication announcements that cross the link name every
//! writer's topic, and every DATA, DATA_FRAG, HEARTBEAT and GAP names its writer. What
//! `ratbot-rtps-topics` counts on an interface, to show which topics cross a link.
//!
//! Only unprotected RTPS is readable: with DDS Security's metadata protection the
//! submessages are encrypted and count as `unknown`. Layouts: DDS-RTPS 2.5, 8.3.3
//! (header, submessage header), 8.3.8 (submessages), 9.6.2.2 (parameter ids).

use std::collections::HashMap;

/// A writer: the GUID prefix of its participant and its entity id.
pub type WriterGuid = ([u8; 12], [u8; 4]);

/// The SEDP built-in publications writer (`ENTITYID_SEDP_BUILTIN_PUBLICATIONS_WRITER`).
const SEDP_PUBLICATIONS_WRITER: [u8; 4] = [0x00, 0x00, 0x03, 0xc2];

const DATA: u8 = 0x15;
const DATA_FRAG: u8 = 0x16;
const HEARTBEAT: u8 = 0x07;
const GAP: u8 = 0x08;
const INFO_SRC: u8 = 0x0c;
/// Submessage ids of DDS Security's protected submessages (SEC_BODY, SEC_PREFIX,
/// SEC_POSTFIX, SRTPS_PREFIX, SRTPS_POSTFIX).
const SECURE: [u8; 5] = [0x30, 0x31, 0x32, 0x33, 0x34];

const PID_SENTINEL: u16 = 0x0001;
const PID_TOPIC_NAME: u16 = 0x0005;
const PID_ENDPOINT_GUID: u16 = 0x005a;

/// Submessages of one kind, per topic and direction.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Counts {
    /// DATA and DATA_FRAG.
    pub data: u64,
    pub heartbeat: u64,
    pub gap: u64,
}

/// The topic of a writer, once its announcement was seen.
#[derive(Debug, Default)]
pub struct TopicCounter {
    topics: HashMap<WriterGuid, String>,
    /// Per (topic, outgoing), user writers only. A writer whose announcement has not
    /// crossed yet counts under `unknown`; protected submessages under `protected`.
    counts: HashMap<(String, bool), Counts>,
}

impl TopicCounter {
    /// Counts one UDP payload; `outgoing` is the direction on the interface. Datagrams that
    /// are not RTPS, or are cut short, are skipped (a sniffer sees what it sees).
    pub fn datagram(&mut self, payload: &[u8], outgoing: bool) {
        if payload.len() < 20 || &payload[..4] != b"RTPS" {
            return;
        }
        let mut source: [u8; 12] = payload[8..20].try_into().unwrap_or_default();
        let mut at = 20;
        while at + 4 <= payload.len() {
            let id = payload[at];
            let flags = payload[at + 1];
            let little = flags & 0x01 != 0;
            let len = u16_at(payload, at + 2, little).unwrap_or(0) as usize;
            let body_start = at + 4;
            // Length 0: the submessage runs to the end of the message (8.3.3.2.3).
            let body_end = if len == 0 {
                payload.len()
            } else {
                (body_start + len).min(payload.len())
            };
            let body = &payload[body_start..body_end];
            match id {
                INFO_SRC if body.len() >= 20 => {
                    source.copy_from_slice(&body[8..20]);
                }
                DATA | DATA_FRAG if body.len() >= 12 => {
                    let writer: [u8; 4] = body[8..12].try_into().unwrap_or_default();
                    if writer == SEDP_PUBLICATIONS_WRITER && id == DATA {
                        self.announcement(body, flags, little);
                    } else if is_user(writer) {
                        self.count(source, writer, outgoing).data += 1;
                    }
                }
                HEARTBEAT | GAP if body.len() >= 8 => {
                    let writer: [u8; 4] = body[4..8].try_into().unwrap_or_default();
                    if is_user(writer) {
                        let c = self.count(source, writer, outgoing);
                        if id == HEARTBEAT {
                            c.heartbeat += 1;
                        } else {
                            c.gap += 1;
                        }
                    }
                }
                _ if SECURE.contains(&id) => {
                    self.counts
                        .entry(("protected".to_string(), outgoing))
                        .or_default()
                        .data += 1;
                }
                _ => {}
            }
            if len == 0 {
                break;
            }
            at = body_start + len;
        }
    }

    /// Every topic seen, with its counts per direction: (topic, outgoing, counts), sorted.
    pub fn report(&self) -> Vec<(String, bool, Counts)> {
        let mut rows: Vec<_> = self
            .counts
            .iter()
            .map(|((t, out), c)| (t.clone(), *out, *c))
            .collect();
        rows.sort_by(|a, b| (&a.0, a.1).cmp(&(&b.0, b.1)));
        rows
    }

    /// The topics whose writers' announcements crossed, with how many writers each.
    pub fn announced(&self) -> Vec<(String, usize)> {
        let mut n: HashMap<&str, usize> = HashMap::new();
        for t in self.topics.values() {
            *n.entry(t).or_default() += 1;
        }
        let mut v: Vec<(String, usize)> = n.into_iter().map(|(t, k)| (t.to_string(), k)).collect();
        v.sort();
        v
    }

    fn count(&mut self, source: [u8; 12], writer: [u8; 4], outgoing: bool) -> &mut Counts {
        let topic = self
            .topics
            .get(&(source, writer))
            .cloned()
            .unwrap_or_else(|| "unknown".to_string());
        self.counts.entry((topic, outgoing)).or_default()
    }

    /// A DATA of the SEDP publications writer: the announced writer's GUID and topic.
    fn announcement(&mut self, body: &[u8], flags: u8, little: bool) {
        let Some(to_qos) = u16_at(body, 2, little) else {
            return;
        };
        let mut at = 4 + to_qos as usize;
        if flags & 0x02 != 0 {
            // Inline QoS (flag Q): a parameter list before the payload.
            let Some(end) = skip_parameters(body, at, little) else {
                return;
            };
            at = end;
        }
        if flags & 0x04 == 0 || body.len() < at + 4 {
            return; // no serialized payload (flag D), e.g. a dispose
        }
        // The encapsulation: PL_CDR_BE 0x0002 or PL_CDR_LE 0x0003.
        let le = match (body[at], body[at + 1]) {
            (0x00, 0x02) => false,
            (0x00, 0x03) => true,
            _ => return,
        };
        let mut p = at + 4;
        let (mut guid, mut topic) = (None, None);
        while p + 4 <= body.len() {
            let (Some(pid), Some(plen)) = (u16_at(body, p, le), u16_at(body, p + 2, le)) else {
                return;
            };
            let value = body.get(p + 4..p + 4 + plen as usize);
            match (pid & 0x3fff, value) {
                (PID_SENTINEL, _) => break,
                (PID_ENDPOINT_GUID, Some(v)) if v.len() >= 16 => {
                    let prefix: [u8; 12] = v[..12].try_into().unwrap_or_default();
                    let entity: [u8; 4] = v[12..16].try_into().unwrap_or_default();
                    guid = Some((prefix, entity));
                }
                (PID_TOPIC_NAME, Some(v)) if v.len() >= 4 => {
                    let n = u32_at(v, 0, le).unwrap_or(0) as usize;
                    if let Some(s) = v.get(4..4 + n) {
                        let s = s.strip_suffix(&[0]).unwrap_or(s);
                        topic = Some(String::from_utf8_lossy(s).into_owned());
                    }
                }
                _ => {}
            }
            p += 4 + plen as usize;
        }
        if let (Some(g), Some(t)) = (guid, topic) {
            self.topics.insert(g, ros_name(&t));
        }
    }
}

/// A ROS 2 topic name from a DDS one (`rt/gait/state` is `/gait/state`).
fn ros_name(dds: &str) -> String {
    match dds.strip_prefix("rt/") {
        Some(rest) => format!("/{rest}"),
        None => dds.to_string(),
    }
}

/// User-defined entities (kind's top two bits 00); built-in ones are 11 (9.3.1.2).
fn is_user(entity: [u8; 4]) -> bool {
    entity[3] & 0xc0 == 0x00
}

fn skip_parameters(b: &[u8], mut at: usize, le: bool) -> Option<usize> {
    loop {
        let pid = u16_at(b, at, le)?;
        let len = u16_at(b, at + 2, le)? as usize;
        at += 4 + len;
        if pid == PID_SENTINEL {
            return Some(at);
        }
    }
}

fn u16_at(b: &[u8], at: usize, le: bool) -> Option<u16> {
    let v: [u8; 2] = b.get(at..at + 2)?.try_into().ok()?;
    Some(if le {
        u16::from_le_bytes(v)
    } else {
        u16::from_be_bytes(v)
    })
}

fn u32_at(b: &[u8], at: usize, le: bool) -> Option<u32> {
    let v: [u8; 4] = b.get(at..at + 4)?.try_into().ok()?;
    Some(if le {
        u32::from_le_bytes(v)
    } else {
        u32::from_be_bytes(v)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const PREFIX: [u8; 12] = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12];
    const WRITER: [u8; 4] = [0, 0, 0x12, 0x03];

    fn header(prefix: [u8; 12]) -> Vec<u8> {
        let mut m = b"RTPS".to_vec();
        m.extend([2, 5, 0x01, 0x0f]);
        m.extend(prefix);
        m
    }

    fn submessage(m: &mut Vec<u8>, id: u8, flags: u8, body: &[u8]) {
        m.push(id);
        m.push(flags | 0x01);
        m.extend((body.len() as u16).to_le_bytes());
        m.extend(body);
    }

    fn param(p: &mut Vec<u8>, pid: u16, value: &[u8]) {
        let padded = value.len().div_ceil(4) * 4;
        p.extend(pid.to_le_bytes());
        p.extend((padded as u16).to_le_bytes());
        p.extend(value);
        p.resize(p.len() + padded - value.len(), 0);
    }

    /// A SEDP publication of `topic` by WRITER of PREFIX, as rustdds sends it.
    fn announcement(topic: &str) -> Vec<u8> {
        let mut body = vec![0, 0, 16, 0];
        body.extend([0, 0, 0x03, 0xc7]); // reader: SEDP publications reader
        body.extend(SEDP_PUBLICATIONS_WRITER);
        body.extend([0, 0, 0, 0, 1, 0, 0, 0]);
        body.extend([0x00, 0x03, 0, 0]);
        let mut guid = PREFIX.to_vec();
        guid.extend(WRITER);
        param(&mut body, PID_ENDPOINT_GUID, &guid);
        let mut name = ((topic.len() + 1) as u32).to_le_bytes().to_vec();
        name.extend(topic.as_bytes());
        name.push(0);
        param(&mut body, PID_TOPIC_NAME, &name);
        body.extend([1, 0, 0, 0]);
        let mut m = header(PREFIX);
        submessage(&mut m, DATA, 0x04, &body);
        m
    }

    fn data(prefix: [u8; 12]) -> Vec<u8> {
        let mut body = vec![0, 0, 16, 0, 0, 0, 0, 0];
        body.extend(WRITER);
        body.extend([0, 0, 0, 0, 7, 0, 0, 0, 0x00, 0x01, 0, 0, 42, 0, 0, 0]);
        let mut hb = vec![0, 0, 0, 0];
        hb.extend(WRITER);
        hb.extend([0u8; 20]);
        let mut m = header(prefix);
        submessage(&mut m, 0x09, 0, &[0u8; 8]); // INFO_TS
        submessage(&mut m, DATA, 0x04, &body);
        submessage(&mut m, HEARTBEAT, 0, &hb);
        m
    }

    #[test]
    fn data_counts_under_the_announced_topic() {
        let mut c = TopicCounter::default();
        c.datagram(&data(PREFIX), true);
        c.datagram(&announcement("rt/joint_commands"), true);
        c.datagram(&data(PREFIX), true);
        c.datagram(&data(PREFIX), false);
        // Another participant's writer with the same entity id is another writer.
        c.datagram(&data([9; 12]), true);
        c.datagram(b"not rtps at all", true);
        c.datagram(&data(PREFIX)[..30], true);
        assert_eq!(c.announced(), [("/joint_commands".to_string(), 1)]);
        let rows = c.report();
        let get = |t: &str, out: bool| {
            rows.iter()
                .find(|r| r.0 == t && r.1 == out)
                .map(|r| r.2)
                .unwrap_or_default()
        };
        assert_eq!(
            get("/joint_commands", true),
            Counts {
                data: 1,
                heartbeat: 1,
                gap: 0
            }
        );
        assert_eq!(get("/joint_commands", false).data, 1);
        // Before the announcement, and the other participant's: unknown.
        assert_eq!(get("unknown", true).data, 2);
    }
}
