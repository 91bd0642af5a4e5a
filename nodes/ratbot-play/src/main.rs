//! `ratbot-play BAG`: publishes a bag over DDS (ROS 2 conventions) with its original
//! relative timing. The stored CDR bytes go out unchanged; each topic's writer offers the
//! QoS recorded in the bag (reliable only if every recorded publisher was, likewise
//! transient-local), as `ros2 bag play` does.

mod raw;

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result, bail, ensure};
use clap::Parser;
use ratbot_bag::names::{dds_topic_from_ros, split_ros_type};
use ratbot_bag::{Bag, BagMessage};
use ratbot_node::ros2_client::QosProfile;
use ratbot_node::ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ratbot_node::{NodeArgs, NodeBuilder, Shutdown, init_logging};
use rustdds::{QosPolicies, RepresentationIdentifier as Rep, Timestamp, TopicKind};

use crate::raw::{Le, Payload, RawSer};

#[derive(Parser)]
#[command(version, about = "Play an MCAP bag over DDS with its original timing")]
struct Cli {
    #[command(flatten)]
    node: NodeArgs,
    bag: PathBuf,
    /// Playback speed factor (2 = twice as fast).
    #[arg(long, default_value_t = 1.0)]
    rate: f64,
    /// Start again from the beginning at the end.
    #[arg(long = "loop")]
    looping: bool,
    /// Only these topics (default: all).
    #[arg(long, num_args = 1..)]
    topics: Vec<String>,
    /// Skip this many seconds from the start of the bag.
    #[arg(long, default_value_t = 0.0)]
    start_offset: f64,
    /// Publish topic FROM as TO (`FROM:=TO`, repeatable).
    #[arg(long = "remap", value_name = "FROM:=TO")]
    remap: Vec<String>,
    /// Seconds to wait after creating the writers (for discovery) before the first message.
    #[arg(long, default_value_t = 1.0)]
    delay: f64,
}

type RawWriter = rustdds::no_key::DataWriter<Payload, RawSer<Le>>;

fn writer_qos(offers: &[ratbot_bag::RecordedQos]) -> QosPolicies {
    let reliable = offers.is_empty() || offers.iter().all(|o| o.reliable);
    let transient = !offers.is_empty() && offers.iter().all(|o| o.transient_local);
    let p = QosProfile::subscription_default()
        .reliability(if reliable {
            // Playback may wait for a slow reader rather than drop what it was asked to send.
            Reliability::Reliable {
                when_full: WhenFull::Wait(Duration::from_millis(100)),
            }
        } else {
            Reliability::BestEffort
        })
        .durability(if transient {
            Durability::TransientLocal
        } else {
            Durability::Volatile
        })
        .history(History::KeepLast { depth: 100 });
    (&p).into()
}

fn parse_remaps(items: &[String]) -> Result<BTreeMap<String, String>> {
    let norm = |s: &str| format!("/{}", s.trim_start_matches('/'));
    items
        .iter()
        .map(|r| match r.split_once(":=") {
            Some((a, b)) if !a.is_empty() && !b.is_empty() => Ok((norm(a), norm(b))),
            _ => bail!("--remap wants FROM:=TO, got `{r}`"),
        })
        .collect()
}

fn main() -> Result<()> {
    ratbot_node::run(node_main())
}

async fn node_main() -> Result<()> {
    init_logging()?;
    let cli: Cli = ratbot_node::parse_cli(|c: &mut Cli| &mut c.node)?;
    ensure!(cli.rate.is_finite() && cli.rate > 0.0, "--rate must be > 0");
    ensure!(
        cli.start_offset.is_finite() && cli.start_offset >= 0.0,
        "--start-offset must be >= 0"
    );
    let remaps = parse_remaps(&cli.remap)?;
    let bag = Bag::open(&cli.bag)?;
    bag.check_ros2()?;
    let wanted: Vec<String> = cli
        .topics
        .iter()
        .map(|t| format!("/{}", t.trim_start_matches('/')))
        .collect();
    let topics: Vec<_> = bag
        .topics()
        .into_iter()
        .filter(|t| wanted.is_empty() || wanted.contains(&t.topic))
        .collect();
    for w in &wanted {
        ensure!(
            topics.iter().any(|t| &t.topic == w),
            "topic {w} is not in {}",
            cli.bag.display()
        );
    }

    let mut messages: Vec<BagMessage> = bag
        .messages()?
        .filter(|m| {
            m.as_ref()
                .map_or(true, |m| topics.iter().any(|t| t.topic == m.topic))
        })
        .collect::<ratbot_bag::Result<_>>()?;
    // Publish in log-time order (stable: equal times keep their file order).
    messages.sort_by_key(|m| m.log_time);
    let Some(first) = messages.first().map(|m| m.log_time) else {
        println!("ratbot-play: {} has no messages to play", cli.bag.display());
        return Ok(());
    };
    let t0 = first + (cli.start_offset * 1e9) as u64;

    let node = NodeBuilder::new("ratbot_play")
        .args(&cli.node)
        .rosout(false)
        .build()?;
    let dp = node.context().domain_participant();
    let publisher = dp
        .create_publisher(&QosPolicies::builder().build())
        .context("DDS publisher")?;
    let mut writers: BTreeMap<String, (RawWriter, String)> = BTreeMap::new();
    for t in &topics {
        let (pkg, name) = split_ros_type(&t.type_name)
            .with_context(|| format!("{}: bad type name {}", t.topic, t.type_name))?;
        let out = remaps
            .get(&t.topic)
            .cloned()
            .unwrap_or_else(|| t.topic.clone());
        let qos = writer_qos(&t.qos);
        let dds_topic = dp
            .create_topic(
                dds_topic_from_ros(&out),
                format!("{pkg}::msg::dds_::{name}_"),
                &qos,
                TopicKind::NoKey,
            )
            .with_context(|| format!("DDS topic for {out}"))?;
        let w = publisher
            .create_datawriter_no_key::<Payload, RawSer<Le>>(&dds_topic, Some(qos))
            .with_context(|| format!("DDS writer for {out}"))?;
        writers.insert(t.topic.clone(), (w, out));
    }
    let shutdown = Shutdown::on_signals()?;
    tokio::select! {
        _ = shutdown.wait() => return Ok(()),
        _ = tokio::time::sleep(Duration::from_secs_f64(cli.delay.max(0.0))) => {}
    }

    let mut published: BTreeMap<String, u64> = BTreeMap::new();
    let mut skipped = 0u64;
    'outer: loop {
        let start = tokio::time::Instant::now();
        for m in messages.iter().filter(|m| m.log_time >= t0) {
            let at = start + Duration::from_secs_f64((m.log_time - t0) as f64 / 1e9 / cli.rate);
            tokio::select! {
                _ = shutdown.wait() => break 'outer,
                _ = tokio::time::sleep_until(at) => {}
            }
            let Some((w, out)) = writers.get(&m.topic) else {
                continue;
            };
            match raw::split(&m.data) {
                Some((rep, payload)) if rep == Rep::CDR_LE => {
                    let data = Payload(bytes::Bytes::copy_from_slice(payload));
                    if let Err(e) = w.write(data, Some(Timestamp::now())) {
                        tracing::warn!(topic = %out, "publish failed: {e}");
                    } else {
                        *published.entry(out.clone()).or_default() += 1;
                    }
                }
                // Our writers send little-endian CDR; anything else cannot be re-labelled
                // without decoding it.
                _ => skipped += 1,
            }
        }
        if !cli.looping {
            break;
        }
    }
    // Let reliable writers deliver what is still queued.
    tokio::time::sleep(Duration::from_millis(300)).await;
    let total: u64 = published.values().sum();
    let per: Vec<String> = published.iter().map(|(t, n)| format!("{t} {n}")).collect();
    println!(
        "ratbot-play: published {total} messages [{}]{}",
        per.join(", "),
        if skipped > 0 {
            format!(", skipped {skipped} not little-endian CDR")
        } else {
            String::new()
        }
    );
    drop(writers);
    drop(publisher);
    node.close().await;
    Ok(())
}
