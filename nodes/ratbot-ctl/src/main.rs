//! `ratbot-ctl`: send a gait command, print a topic or a live status line, for people
//! without ROS 2.

mod status;

use std::io::Write as _;
use std::time::{Duration, Instant};

use anyhow::{Result, bail};
use clap::{Parser, Subcommand};
use ratbot_core::ControllerKind;
use ratbot_node::ratbot_msgs::RosMessage;
use ratbot_node::ratbot_msgs::diagnostic_msgs::DiagnosticArray;
use ratbot_node::ratbot_msgs::nav_msgs::Odometry;
use ratbot_node::ratbot_msgs::ratbot::{GaitCommand, GaitState, SpineState};
use ratbot_node::ratbot_msgs::sensor_msgs::{Imu, JointState};
use ratbot_node::ratbot_msgs::std_msgs::Bool;
use ratbot_node::{NodeArgs, NodeBuilder, RatNode, Shutdown, init_logging, qos};

#[derive(Parser)]
#[command(
    version,
    about = "Drive and watch the rat robot over DDS (ROS 2 conventions)"
)]
struct Cli {
    #[command(flatten)]
    node: NodeArgs,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Publish one ratbot_msgs/GaitCommand on /gait/command.
    Gait {
        /// Stride frequency, Hz (0 stands).
        #[arg(long)]
        frequency: f64,
        /// non-spine, spine or balance-spine.
        #[arg(long, default_value = "balance-spine")]
        controller: ControllerKind,
        /// Spine amplitude alpha, rad.
        #[arg(long, default_value_t = 0.3)]
        amplitude: f64,
        /// How long to wait for the subscribers to be discovered, s.
        #[arg(long, default_value_t = 5.0)]
        wait: f64,
        /// Publish once this many subscribers of /gait/command have matched (gait and
        /// spine by default; add one for each recorder that should see the command).
        #[arg(long, default_value_t = 2)]
        subscribers: usize,
        /// Publish the command again this many times a second until Ctrl-C (or
        /// --for): keeps a gait node's --command-lease alive.
        #[arg(long, value_name = "HZ")]
        repeat: Option<f64>,
        /// With --repeat: stop after this many seconds.
        #[arg(long = "for", value_name = "SECONDS", requires = "repeat")]
        repeat_for: Option<f64>,
    },
    /// Print the messages of a topic as JSON lines.
    Echo {
        /// /gait/state, /gait/command, /spine/state, /joint_commands, /joint_states,
        /// /imu/data, /sim/odom, /diagnostics or /estop.
        topic: String,
        /// Stop after this many messages.
        #[arg(long)]
        count: Option<u64>,
    },
    /// Print one status line every few seconds: stride frequency (/gait/state), controller
    /// (/spine/state), roll and pitch (/imu/data), messages recorded and any node whose
    /// /diagnostics status is WARN, ERROR or STALE or that has gone silent.
    Status {
        /// Seconds between lines.
        #[arg(long, default_value_t = 5.0, value_name = "SECONDS")]
        every: f64,
        /// A topic or node not heard from for this long is reported silent, s.
        #[arg(long, default_value_t = 3.0, value_name = "SECONDS")]
        silent_after: f64,
        /// Nodes that should be there (comma-separated ROS names, e.g.
        /// ratbot_gait,ratbot_spine): one never heard from is reported.
        #[arg(long, value_delimiter = ',', value_name = "NODES")]
        expect: Vec<String>,
        /// Stop after this many lines.
        #[arg(long)]
        count: Option<u64>,
    },
}

fn main() -> Result<()> {
    ratbot_node::run(node_main())
}

async fn node_main() -> Result<()> {
    init_logging()?;
    let cli = Cli::parse();
    let mut node = NodeBuilder::new("ratbot_ctl").args(&cli.node).build()?;
    let result = match cli.command {
        Command::Gait {
            frequency,
            controller,
            amplitude,
            wait,
            subscribers,
            repeat,
            repeat_for,
        } => {
            let cmd = GaitCommand {
                stride_frequency: frequency,
                controller: controller.code(),
                spine_amplitude: amplitude,
            };
            send_gait(&mut node, cmd, wait, subscribers, repeat, repeat_for).await
        }
        Command::Echo { topic, count } => echo(&mut node, &topic, count).await,
        Command::Status {
            every,
            silent_after,
            expect,
            count,
        } => status_lines(&mut node, every, silent_after, expect, count).await,
    };
    node.close().await;
    result
}

/// How long `gait` waits for its subscribers to acknowledge the command before it exits.
const ACK_WAIT: Duration = Duration::from_secs(10);

async fn send_gait(
    node: &mut RatNode,
    cmd: GaitCommand,
    wait: f64,
    subscribers: usize,
    repeat: Option<f64>,
    repeat_for: Option<f64>,
) -> Result<()> {
    if !(wait.is_finite() && wait >= 0.0) {
        bail!("--wait must be a number of seconds");
    }
    if repeat.is_some_and(|hz| !(hz.is_finite() && hz > 0.0 && hz <= 1000.0)) {
        bail!("--repeat must be in (0, 1000] Hz");
    }
    if repeat_for.is_some_and(|s| !(s.is_finite() && s >= 0.0)) {
        bail!("--for must be a number of seconds");
    }
    let publisher = node.acked_publisher::<GaitCommand>("/gait/command", qos::reliable())?;
    // A reliable, volatile command reaches only the readers matched when it is written.
    let found = publisher
        .wait_for_matched(subscribers, Duration::from_secs_f64(wait))
        .await;
    if !found {
        let seen = publisher.matched();
        tracing::warn!(
            "{seen} of {subscribers} subscribers of /gait/command discovered within {wait} s; publishing anyway"
        );
    }
    publisher.publish(cmd.clone())?;
    if let Some(hz) = repeat {
        let shutdown = Shutdown::on_signals()?;
        let mut every = tokio::time::interval(Duration::from_secs_f64(1.0 / hz));
        every.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        every.tick().await; // the first tick is now: already published
        let until = repeat_for.map(|s| tokio::time::Instant::now() + Duration::from_secs_f64(s));
        let mut sent = 1u64;
        loop {
            let end = async {
                match until {
                    Some(t) => tokio::time::sleep_until(t).await,
                    None => std::future::pending().await,
                }
            };
            tokio::select! {
                _ = shutdown.wait() => break,
                _ = end => break,
                _ = every.tick() => {
                    // A failed write (no room in the send window) is said and retried
                    // at the next tick; the lease only needs some of them.
                    match publisher.publish(cmd.clone()) {
                        Ok(()) => sent += 1,
                        Err(e) => tracing::warn!("publish failed: {e}"),
                    }
                }
            }
        }
        tracing::info!("published the command {sent} times");
    }
    // The writer stays until every matched reader acknowledged the command: a sample
    // lost on the link, or written before a secured reader's keys arrived, is repaired
    // only while it lives (a fixed 0.5 s lost single commands with DDS Security).
    if publisher.matched() > 0 && !publisher.wait_acknowledged(ACK_WAIT).await {
        tracing::warn!(
            "not every subscriber of /gait/command acknowledged the command within {} s",
            ACK_WAIT.as_secs()
        );
    }
    println!("{}", serde_json::to_string(&cmd)?);
    Ok(())
}

async fn echo(node: &mut RatNode, topic: &str, count: Option<u64>) -> Result<()> {
    match topic {
        "/gait/state" => echo_as::<GaitState>(node, topic, count, false).await,
        "/gait/command" => echo_as::<GaitCommand>(node, topic, count, false).await,
        "/spine/state" => echo_as::<SpineState>(node, topic, count, false).await,
        "/joint_commands" | "/joint_states" => {
            echo_as::<JointState>(node, topic, count, topic == "/joint_states").await
        }
        "/imu/data" => echo_as::<Imu>(node, topic, count, true).await,
        "/sim/odom" => echo_as::<Odometry>(node, topic, count, true).await,
        "/diagnostics" => echo_as::<DiagnosticArray>(node, topic, count, false).await,
        "/estop" => echo_as::<Bool>(node, topic, count, false).await,
        other => bail!(
            "unknown topic {other}: this tool knows /gait/state, /gait/command, /spine/state, /joint_commands, /joint_states, /imu/data, /sim/odom, /diagnostics, /estop"
        ),
    }
}

async fn echo_as<M: RosMessage + serde::Serialize + 'static>(
    node: &mut RatNode,
    topic: &str,
    count: Option<u64>,
    sensor: bool,
) -> Result<()> {
    // Best effort subscribes to both reliable and best-effort writers.
    let q = if sensor {
        qos::sensor_data()
    } else {
        qos::reliable()
    };
    let sub = node.subscription::<M>(topic, q)?;
    let shutdown = Shutdown::on_signals()?;
    let mut n = 0u64;
    while count.is_none_or(|c| n < c) {
        tokio::select! {
            _ = shutdown.wait() => break,
            (msg, _) = sub.recv() => {
                println!("{}", serde_json::to_string(&msg)?);
                n += 1;
            }
        }
    }
    Ok(())
}

async fn status_lines(
    node: &mut RatNode,
    every: f64,
    silent_after: f64,
    expect: Vec<String>,
    count: Option<u64>,
) -> Result<()> {
    if !(every.is_finite() && every > 0.0) {
        bail!("--every must be a positive number of seconds");
    }
    if !(silent_after.is_finite() && silent_after > 0.0) {
        bail!("--silent-after must be a positive number of seconds");
    }
    let judge = status::Judge {
        silent_after,
        expect,
        own_name: node.base_name().to_string(),
    };
    let gait = node.subscription::<GaitState>("/gait/state", qos::reliable())?;
    let spine = node.subscription::<SpineState>("/spine/state", qos::reliable())?;
    // Best effort matches both best-effort and reliable IMU writers.
    let imu = node.subscription::<Imu>("/imu/data", qos::sensor_data())?;
    let diag = node.subscription::<DiagnosticArray>("/diagnostics", qos::diagnostics())?;
    let shutdown = Shutdown::on_signals()?;
    let start = Instant::now();
    let t = || start.elapsed().as_secs_f64();
    let mut latest = status::Latest::default();
    let mut tick = tokio::time::interval(Duration::from_secs_f64(every));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    tick.tick().await; // the first tick is now: say something after one period
    let mut printed = 0u64;
    while count.is_none_or(|c| printed < c) {
        tokio::select! {
            _ = shutdown.wait() => break,
            (m, _) = gait.recv() => latest.gait(t(), m.stride_frequency),
            (m, _) = spine.recv() => latest.spine(t(), m.controller),
            (m, _) = imu.recv() => latest.imu(t(), &m.orientation),
            (m, _) = diag.recv() => latest.diagnostics(t(), &m),
            _ = tick.tick() => {
                // A closed stdout (`| head`) ends the tool instead of panicking.
                let line = latest.line(t(), &judge);
                if writeln!(std::io::stdout(), "{line}").is_err() {
                    break;
                }
                printed += 1;
            }
        }
    }
    Ok(())
}
