//! `ratbot-record -o FILE.mcap [TOPIC...]`: records DDS topics (ROS 2 conventions) to MCAP
//! with the serialized bytes as received. See `nodes/lib/ratbot-bag/README.md`.

mod bench;
mod discovery;
mod raw;

use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Parser;
use ratbot_bag::{BagWriter, ChannelId, RATBOT_METADATA, SplitPolicy, TopicSpec, WriterOptions};
use ratbot_node::ros2_client::QosProfile;
use ratbot_node::ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ratbot_node::{Diagnostics, NodeArgs, NodeBuilder, Shutdown, Status, init_logging};
use rustdds::{GUID, QosPolicies, TopicKind};
use tokio::sync::mpsc;

use crate::discovery::{SeenTopic, request_for, seen_topics};
use crate::raw::{RawAdapter, RawSample, timestamp_ns};

#[derive(Parser)]
#[command(version, about = "Record DDS topics (ROS 2 conventions) to MCAP")]
struct Cli {
    #[command(flatten)]
    node: NodeArgs,
    /// Output file (with splits: FILE_0.mcap, FILE_1.mcap, ...).
    #[arg(short, long, required_unless_present = "bench")]
    output: Option<PathBuf>,
    /// Topics to record (default: every topic discovered within --discovery-time).
    topics: Vec<String>,
    /// Follow discovery: also record topics that appear later.
    #[arg(long)]
    all: bool,
    /// Seconds to wait for discovery before recording the topics seen so far
    /// (without --all and without TOPIC arguments).
    #[arg(long, default_value_t = 2.0)]
    discovery_time: f64,
    /// Start a new file after this many bytes (checked at each flush).
    #[arg(long)]
    max_bag_size: Option<u64>,
    /// Start a new file after this many seconds.
    #[arg(long)]
    max_bag_duration: Option<f64>,
    /// Reader history depth per topic (keep last N): how much a burst may queue.
    #[arg(long, default_value_t = 1000)]
    queue: usize,
    /// Extra metadata stored in the `ratbot` metadata record, KEY=VALUE (repeatable).
    #[arg(long = "metadata", value_name = "KEY=VALUE")]
    metadata: Vec<String>,
    /// Stop after this many seconds.
    #[arg(long)]
    duration: Option<f64>,
    /// Measure the write path against the plain mcap writer and exit.
    #[arg(long)]
    bench: bool,
    /// Largest sample recorded, bytes; a larger one is dropped as it arrives (on its
    /// first fragment), so one huge sample cannot stall a topic or the recorder's memory.
    #[arg(long, default_value_t = ratbot_node::context::DEFAULT_MAX_FRAGMENTED_SAMPLE_BYTES)]
    max_sample_bytes: usize,
}

/// Where the samples go, and what happened to writing.
struct Sink {
    writer: Option<BagWriter>,
    /// Why writing stopped (a full disk, a write error): from then on nothing is written,
    /// the file keeps what was flushed, and /diagnostics says so until the recorder stops.
    failure: Option<String>,
    /// Samples that arrived after writing stopped.
    lost: u64,
}

impl Sink {
    fn fail(&mut self, what: &str, e: &dyn std::error::Error, diag: &Diagnostics) {
        if self.failure.is_some() {
            return;
        }
        let file = self
            .writer
            .as_ref()
            .and_then(|w| w.paths().last().cloned())
            .map(|p| p.display().to_string())
            .unwrap_or_default();
        // The whole chain: the OS's reason ("No space left on device") is at its end.
        let mut why = format!("{what}: {e}");
        let mut source = e.source();
        let mut last = e.to_string();
        while let Some(s) = source {
            let text = s.to_string();
            if text != last {
                why.push_str(&format!(": {text}"));
            }
            last = text;
            source = s.source();
        }
        tracing::error!(
            "recording stopped, {why}; {file} keeps what was flushed before (`ratbot-bag recover {file} -o FIXED.mcap` saves it); still running so that this is seen, stop with Ctrl-C"
        );
        // Dropping the writer would try to write the summary to the full disk: forget the
        // half-written chunk instead; the file on disk ends with the last good flush.
        if let Some(w) = self.writer.take() {
            std::mem::forget(w);
        }
        self.failure = Some(why);
        publish_status(diag, self, None);
    }

    fn store(&mut self, s: Sample, stats: &mut [TopicStats], diag: &Diagnostics) {
        if let Some(st) = stats.get_mut(s.channel) {
            st.note(s.writer, s.sequence, s.bytes.len(), s.log_time);
        }
        let Some(w) = self.writer.as_mut() else {
            self.lost += 1;
            return;
        };
        if let Err(e) = w.write(s.channel, s.log_time, s.publish_time, &s.bytes) {
            self.lost += 1;
            self.fail("cannot write", &e, diag);
        }
    }
}

/// One `/diagnostics` status for the recorder: OK with counts, or ERROR with the reason
/// writing stopped.
fn publish_status(diag: &Diagnostics, sink: &Sink, totals: Option<(u64, u64, usize)>) {
    let status = match &sink.failure {
        Some(why) => Status::error("recording", &format!("stopped: {why}"))
            .kv("lost_after_failure", sink.lost),
        None => Status::ok("recording", "writing"),
    };
    let status = match totals {
        Some((messages, drops, topics)) => status
            .kv("messages", messages)
            .kv("dropped", drops)
            .kv("topics", topics),
        None => status,
    };
    let _ = diag.publish([status]);
}

/// One received sample on its way to the file.
struct Sample {
    channel: ChannelId,
    log_time: u64,
    publish_time: u64,
    bytes: Vec<u8>,
    writer: GUID,
    sequence: i64,
}

/// A gap this soon after a writer's first sample is counted as `at join`, not dropped. A
/// volatile reader is owed only what a writer wrote after it matched the reader, and the
/// two sides match at different moments: until the writer has matched us we may already
/// receive its samples (sent by multicast to its other readers), and the ones we miss then
/// come back as a GAP, never as data. Measured on the two test hosts at 20 % loss under
/// load: such gaps within the first 0.2 s; 5 s leaves room for discovery repaired through
/// heavy loss. A gap counted here is still reported, apart.
const JOIN_WINDOW_NS: u64 = 5_000_000_000;

#[derive(Default)]
struct TopicStats {
    messages: u64,
    drops: u64,
    at_join: u64,
    bytes: u64,
    /// Per writer: last sequence number, log time of its first sample.
    writers: HashMap<GUID, (i64, u64)>,
}

impl TopicStats {
    /// Counts a gap in a writer's sequence numbers as dropped samples (lost on the wire,
    /// or overwritten in a full reader history), or as `at_join` within
    /// [`JOIN_WINDOW_NS`] of its first sample.
    fn note(&mut self, writer: GUID, seq: i64, len: usize, log_time: u64) {
        self.messages += 1;
        self.bytes += len as u64;
        let (last, first_time) = self.writers.entry(writer).or_insert((seq - 1, log_time));
        if seq > *last + 1 {
            let gap = (seq - *last - 1) as u64;
            if log_time.saturating_sub(*first_time) < JOIN_WINDOW_NS {
                self.at_join += gap;
            } else {
                self.drops += gap;
            }
        }
        *last = seq;
    }
}

fn parse_metadata(items: &[String]) -> Result<BTreeMap<String, String>> {
    items
        .iter()
        .map(|kv| match kv.split_once('=') {
            Some((k, v)) if !k.is_empty() => Ok((k.to_string(), v.to_string())),
            _ => bail!("--metadata wants KEY=VALUE, got `{kv}`"),
        })
        .collect()
}

fn reader_qos(req: ratbot_bag::RecordedQos, depth: usize) -> QosPolicies {
    let p = QosProfile::subscription_default()
        .reliability(if req.reliable {
            Reliability::Reliable {
                when_full: WhenFull::DEFAULT,
            }
        } else {
            Reliability::BestEffort
        })
        .durability(if req.transient_local {
            Durability::TransientLocal
        } else {
            Durability::Volatile
        })
        .history(History::KeepLast { depth });
    (&p).into()
}

#[tokio::main(flavor = "current_thread")]
async fn main() -> Result<()> {
    init_logging()?;
    let cli: Cli = ratbot_node::parse_cli(|c: &mut Cli| &mut c.node)?;
    if cli.bench {
        return bench::run();
    }
    let Some(output) = cli.output.clone() else {
        bail!("--output is required");
    };
    let mut metadata = Vec::new();
    let user = parse_metadata(&cli.metadata)?;
    if !user.is_empty() {
        metadata.push((RATBOT_METADATA.to_string(), user));
    }
    let options = WriterOptions {
        split: SplitPolicy {
            max_bytes: cli.max_bag_size,
            max_duration: cli.max_bag_duration.map(Duration::from_secs_f64),
        },
        metadata,
        ..WriterOptions::default()
    };
    let explicit: Vec<String> = cli
        .topics
        .iter()
        .map(|t| format!("/{}", t.trim_start_matches('/')))
        .collect();

    ratbot_node::context::set_max_fragmented_sample_bytes(cli.max_sample_bytes);
    let mut node = NodeBuilder::new("ratbot_record")
        .args(&cli.node)
        .rosout(false)
        .build()?;
    let diag = node.diagnostics()?;
    let dp = node.context().domain_participant();
    let subscriber = dp
        .create_subscriber(&QosPolicies::builder().build())
        .context("DDS subscriber")?;
    let writer = BagWriter::create(&output, options)
        .with_context(|| format!("cannot create {}", output.display()))?;
    let mut sink = Sink {
        writer: Some(writer),
        failure: None,
        lost: 0,
    };
    let shutdown = Shutdown::on_signals()?;
    let (tx, mut rx) = mpsc::channel::<Sample>(65_536);

    let started = Instant::now();
    let discovery_window = Duration::from_secs_f64(cli.discovery_time.max(0.0));
    let mut subscribed: BTreeMap<String, ChannelId> = BTreeMap::new();
    let mut skipped: BTreeMap<String, String> = BTreeMap::new();
    let mut stats: Vec<TopicStats> = Vec::new();
    let mut tasks = Vec::new();
    let mut poll = tokio::time::interval(Duration::from_millis(200));
    let mut flush = tokio::time::interval(Duration::from_millis(250));
    let mut status = tokio::time::interval(Duration::from_secs(1));
    let deadline = cli.duration.map(|d| started + Duration::from_secs_f64(d));
    tracing::info!(file = %output.display(), "recording");

    loop {
        tokio::select! {
            _ = shutdown.wait() => break,
            _ = poll.tick() => {
                if deadline.is_some_and(|d| Instant::now() >= d) {
                    break;
                }
                // Which topics may still be added: explicit ones until all are found, every
                // topic with --all, or every topic until the discovery window closes.
                let open = cli.all || !explicit.is_empty() || started.elapsed() <= discovery_window;
                if !open {
                    continue;
                }
                for (topic, seen) in seen_topics(&dp) {
                    if subscribed.contains_key(&topic) || skipped.contains_key(&topic) {
                        continue;
                    }
                    if !explicit.is_empty() && !explicit.contains(&topic) {
                        continue;
                    }
                    let Some(writer) = sink.writer.as_mut() else { continue };
                    match subscribe(&dp, &subscriber, writer, &topic, &seen, cli.queue, tx.clone(), stats.len()) {
                        Ok((ch, task)) => {
                            tracing::info!(%topic, r#type = seen.ros_type.as_deref().unwrap_or(""), reliable = request_for(&seen.offers).reliable, "recording topic");
                            subscribed.insert(topic, ch);
                            stats.push(TopicStats::default());
                            tasks.push(task);
                        }
                        Err(why) => {
                            tracing::warn!(%topic, dds_type = %seen.dds_type, "not recorded: {why}");
                            skipped.insert(topic, why.to_string());
                        }
                    }
                }
            }
            Some(s) = rx.recv() => {
                sink.store(s, &mut stats, &diag);
                // Drain what is queued without going back through select.
                while let Ok(s) = rx.try_recv() {
                    sink.store(s, &mut stats, &diag);
                }
            }
            _ = flush.tick() => {
                if let Some(w) = sink.writer.as_mut()
                    && let Err(e) = w.flush_if_due()
                {
                    sink.fail("cannot flush", &e, &diag);
                }
            }
            _ = status.tick() => {
                let total: u64 = stats.iter().map(|s| s.messages).sum();
                let drops: u64 = stats.iter().map(|s| s.drops).sum();
                publish_status(&diag, &sink, Some((total, drops, subscribed.len())));
            }
        }
    }
    for t in &tasks {
        t.abort();
    }
    // What the reader tasks queued before they stopped still goes in the file.
    while let Ok(s) = rx.try_recv() {
        sink.store(s, &mut stats, &diag);
    }
    let files = match sink.writer.take() {
        Some(w) => {
            let paths = w.paths().to_vec();
            match w.finish() {
                Ok(files) => files,
                Err(e) => {
                    sink.fail("cannot finish the file", &e, &diag);
                    paths
                }
            }
        }
        None => Vec::new(),
    };
    for t in tasks {
        let _ = t.await;
    }
    let secs = started.elapsed().as_secs_f64();
    let total: u64 = stats.iter().map(|s| s.messages).sum();
    let drops: u64 = stats.iter().map(|s| s.drops).sum();
    let per_topic: Vec<String> = subscribed
        .iter()
        .map(|(t, &ch)| {
            let s = &stats[ch];
            if s.at_join > 0 {
                format!(
                    "{t} {} ({} dropped, {} not owed at join)",
                    s.messages, s.drops, s.at_join
                )
            } else {
                format!("{t} {} ({} dropped)", s.messages, s.drops)
            }
        })
        .collect();
    let names: Vec<String> = files.iter().map(|p| p.display().to_string()).collect();
    println!(
        "ratbot-record: {total} messages, {drops} dropped, {:.1} s, {} topics [{}]{} -> {}",
        secs,
        subscribed.len(),
        per_topic.join(", "),
        if skipped.is_empty() {
            String::new()
        } else {
            format!(
                ", not recorded: {}",
                skipped.keys().cloned().collect::<Vec<_>>().join(" ")
            )
        },
        names.join(" ")
    );
    drop((subscriber, diag));
    node.close().await;
    match sink.failure {
        Some(why) => bail!(
            "recording stopped early: {why}; {} samples arrived after that",
            sink.lost
        ),
        None => Ok(()),
    }
}

/// Adds the topic to the bag and starts a task that forwards its raw samples.
#[allow(clippy::too_many_arguments)]
fn subscribe(
    dp: &rustdds::DomainParticipant,
    subscriber: &rustdds::Subscriber,
    writer: &mut BagWriter,
    topic: &str,
    seen: &SeenTopic,
    depth: usize,
    tx: mpsc::Sender<Sample>,
    index: usize,
) -> Result<(ChannelId, tokio::task::JoinHandle<()>)> {
    let Some(ros_type) = &seen.ros_type else {
        bail!("`{}` is not a ROS 2 message type", seen.dds_type);
    };
    let request = request_for(&seen.offers);
    let ch = writer.add_topic(TopicSpec {
        topic: topic.to_string(),
        type_name: ros_type.clone(),
        qos: seen.offers.clone(),
    })?;
    debug_assert_eq!(ch, index);
    let qos = reader_qos(request, depth);
    let dds_topic = dp
        .create_topic(
            seen.dds_topic.clone(),
            seen.dds_type.clone(),
            &qos,
            TopicKind::NoKey,
        )
        .context("DDS topic")?;
    let reader = subscriber
        .create_simple_datareader_no_key::<RawSample, RawAdapter>(&dds_topic, Some(qos))
        .context("DDS reader")?;
    let task = tokio::spawn(async move {
        use futures::StreamExt;
        let stream = reader.as_async_stream();
        futures::pin_mut!(stream);
        while let Some(r) = stream.next().await {
            let Ok(dcc) = r else { continue };
            let log_time = timestamp_ns(dcc.receive_instant);
            let publish_time = dcc.source_timestamp().map(timestamp_ns).unwrap_or(log_time);
            let sample = Sample {
                channel: ch,
                log_time,
                publish_time,
                writer: dcc.writer_guid,
                sequence: dcc.sequence_number.into(),
                bytes: dcc.into_value().0,
            };
            if tx.send(sample).await.is_err() {
                break;
            }
        }
    });
    Ok((ch, task))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_at_a_writers_join_are_counted_apart_from_drops() {
        let w = GUID::GUID_UNKNOWN;
        let s = 1_000_000_000u64;
        let mut st = TopicStats::default();
        st.note(w, 10, 1, 5 * s);
        st.note(w, 13, 1, 5 * s + s / 10);
        assert_eq!((st.drops, st.at_join), (0, 2));
        st.note(w, 14, 1, 11 * s);
        st.note(w, 20, 1, 11 * s + s / 10);
        assert_eq!((st.drops, st.at_join, st.messages), (5, 2, 4));
    }
}
