//! `ratbot-record -o FILE.mcap [TOPIC...]`: records DDS topics (ROS 2 conventions) to MCAP
//! with the serialized bytes as received. See `nodes/lib/ratbot-bag/README.md`.

mod bench;
mod discovery;
mod raw;
mod sink;
mod subscribe;
mod topic_stats;

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Parser;
use ratbot_bag::{BagWriter, ChannelId, RATBOT_METADATA, SplitPolicy, WriterOptions};
use ratbot_node::{NodeArgs, NodeBuilder, Shutdown, init_logging};
use rustdds::QosPolicies;
use tokio::sync::mpsc;

use crate::discovery::{request_for, seen_topics};
use crate::sink::{Sample, Sink, publish_status};
use crate::subscribe::subscribe;
use crate::topic_stats::TopicStats;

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

fn parse_metadata(items: &[String]) -> Result<BTreeMap<String, String>> {
    items
        .iter()
        .map(|kv| match kv.split_once('=') {
            Some((k, v)) if !k.is_empty() => Ok((k.to_string(), v.to_string())),
            _ => bail!("--metadata wants KEY=VALUE, got `{kv}`"),
        })
        .collect()
}

fn main() -> Result<()> {
    ratbot_node::run(node_main())
}

async fn node_main() -> Result<()> {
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
                            tracing::warn!(%topic, dds_type = %seen.dds_type, "not recorded: {why:#}");
                            skipped.insert(topic, format!("{why:#}"));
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
