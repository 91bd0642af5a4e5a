//! Round trip through the node runtime: `ping` publishes an `/imu/data`-sized
//! `sensor_msgs/Imu` at a fixed rate, `pong` (another process) echoes each one back, and
//! `ping` times the round trip on its own monotonic clock (the sequence number rides in
//! `orientation.x`, so no clock is shared between the processes).

use std::time::{Duration, Instant};

use anyhow::Result;
use ratbot_node::ratbot_msgs::geometry_msgs::{Quaternion, Vector3};
use ratbot_node::ratbot_msgs::sensor_msgs::Imu;
use ratbot_node::ratbot_msgs::std_msgs::Header;
use ratbot_node::{EventLoopPlace, NodeArgs, NodeBuilder, Rate, Shutdown, qos};

use crate::stats::Summary;

pub const PING_TOPIC: &str = "/bench/ping";
pub const PONG_TOPIC: &str = "/bench/pong";

/// QoS of the ping and pong topics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum QosKind {
    /// `qos::sensor_data()`, what `/imu/data` uses.
    BestEffort,
    /// `qos::reliable()`, what the gait and spine topics use.
    Reliable,
}

impl QosKind {
    fn profile(self) -> ratbot_node::ros2_client::QosProfile {
        match self {
            QosKind::BestEffort => qos::sensor_data(),
            QosKind::Reliable => qos::reliable(),
        }
    }
}

/// A sample the size of a real `/imu/data` message (320 bytes of CDR payload).
pub fn imu_sample(seq: u64) -> Imu {
    Imu {
        header: Header {
            stamp: Default::default(),
            frame_id: "imu_link".into(),
        },
        orientation: Quaternion {
            x: seq as f64,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        },
        orientation_covariance: [0.0; 9],
        angular_velocity: Vector3::default(),
        angular_velocity_covariance: [0.0; 9],
        linear_acceleration: Vector3::default(),
        linear_acceleration_covariance: [0.0; 9],
    }
}

/// Where the pong handles a ping.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Handler {
    /// In the node's tokio task (`TypedSubscription::recv`), as every ratbot node does,
    /// with the DDS event loop on the node's runtime.
    Task,
    /// On rustdds's event-loop thread (`TypedSubscription::listen`, the loop on its own
    /// thread), as `ddsperf pong`'s listener does: no hand-off per message.
    Listener,
    /// The task's loop as a `ratbot_node::inline` task, polled where it is woken: on
    /// rustdds's event-loop thread (on its own thread) for a sample.
    Inline,
}

/// A ping or pong node. A task reads where every node's DDS event loop runs by default,
/// on the node's runtime; listeners and inline tasks are measured where they cost least,
/// with the loop on rustdds's own thread (on the runtime its reactor's wake-up comes on
/// top: 46 -> 58 us per echo in a same-binary A/B, `nodes/ratbot-bench/README.md`).
fn bench_node(name: &str, args: &NodeArgs, handler: Handler) -> Result<ratbot_node::RatNode> {
    let mut dds = args.dds_config()?;
    if handler != Handler::Task {
        dds.event_loop = EventLoopPlace::Thread;
    }
    Ok(NodeBuilder::new(name)
        .args(args)
        .dds(dds)
        .rosout(false)
        .build()?)
}

/// Echoes every ping back until shutdown.
pub async fn pong(args: &NodeArgs, q: QosKind, handler: Handler) -> Result<()> {
    let mut node = bench_node("bench_pong", args, handler)?;
    let sub = node.subscription::<Imu>(PING_TOPIC, q.profile())?;
    let publ = node.publisher::<Imu>(PONG_TOPIC, q.profile())?;
    let shutdown = Shutdown::on_signals()?;
    match handler {
        Handler::Task => echo_until_shutdown(shutdown, sub, publ).await,
        Handler::Listener => {
            let listener = sub.listen(move |msg, _| {
                if let Err(e) = publ.publish(msg) {
                    tracing::warn!("{e}");
                }
            });
            shutdown.wait().await;
            drop(listener);
        }
        Handler::Inline => {
            ratbot_node::inline::spawn(echo_until_shutdown(shutdown, sub, publ)).await?;
        }
    }
    node.close().await;
    Ok(())
}

/// The pong's loop, in the node's task or as an inline task.
async fn echo_until_shutdown(
    shutdown: Shutdown,
    sub: ratbot_node::TypedSubscription<Imu>,
    publ: ratbot_node::TypedPublisher<Imu>,
) {
    loop {
        tokio::select! {
            _ = shutdown.wait() => break,
            (msg, _) = sub.recv() => {
                if let Err(e) = publ.publish(msg) {
                    tracing::warn!("{e}");
                }
            }
        }
    }
}

/// What `ping` measured.
#[derive(Debug, Clone)]
pub struct PingResult {
    pub rtt: Summary,
    pub sent: u64,
    pub lost: u64,
}

/// Send instants by sequence number; a ring large enough for any sane rate x timeout.
const RING: usize = 1 << 14;

/// What the ping knows of its pings and their echoes.
struct Echoes {
    sent_at: Vec<Option<Instant>>,
    /// Last sequence number sent.
    seq: u64,
    first_echo: Option<Instant>,
    /// Echoes of pings after this one are counted.
    counting_from: Option<u64>,
    rtts: Vec<Duration>,
}

impl Echoes {
    fn new() -> Self {
        Self {
            sent_at: vec![None; RING],
            seq: 0,
            first_echo: None,
            counting_from: None,
            rtts: Vec::new(),
        }
    }

    /// An echo arrived at `now`.
    fn echo(&mut self, msg: &Imu, now: Instant) {
        let s = msg.orientation.x;
        if !(s.is_finite() && s >= 1.0 && s <= self.seq as f64) {
            return; // not one of ours (or from an earlier run)
        }
        let s = s as u64;
        let Some(t) = self.sent_at[(s as usize) % RING].take() else {
            return;
        };
        self.first_echo.get_or_insert(now);
        if self.counting_from.is_some_and(|c| s > c) {
            self.rtts.push(now.duration_since(t));
        }
    }
}

fn lock(e: &std::sync::Mutex<Echoes>) -> std::sync::MutexGuard<'_, Echoes> {
    e.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// The next message, or never without a subscription (the listener has it).
async fn recv_or_never(
    sub: Option<&ratbot_node::TypedSubscription<Imu>>,
) -> (Imu, ratbot_node::ros2_client::MessageInfo) {
    match sub {
        Some(sub) => sub.recv().await,
        None => std::future::pending().await,
    }
}

/// Pings at `hz` for `duration` after the first echo (plus `warmup`, not counted). With
/// `Handler::Listener` the echoes are timed on rustdds's event-loop thread, as
/// `ddsperf ping` times them in its listener; with `Handler::Inline` there too, by a
/// receive loop polled where it is woken.
pub async fn ping(
    args: &NodeArgs,
    q: QosKind,
    handler: Handler,
    hz: f64,
    warmup: Duration,
    duration: Duration,
) -> Result<PingResult> {
    let mut node = bench_node("bench_ping", args, handler)?;
    let publ = node.publisher::<Imu>(PING_TOPIC, q.profile())?;
    let sub = node.subscription::<Imu>(PONG_TOPIC, q.profile())?;
    let shutdown = Shutdown::on_signals()?;
    let echoes = std::sync::Arc::new(std::sync::Mutex::new(Echoes::new()));
    let (sub, listener, inline) = match handler {
        Handler::Task => (Some(sub), None, None),
        Handler::Listener => {
            let e = std::sync::Arc::clone(&echoes);
            let listener = sub.listen(move |msg, _| {
                let now = Instant::now();
                lock(&e).echo(&msg, now);
            });
            (None, Some(listener), None)
        }
        Handler::Inline => {
            let e = std::sync::Arc::clone(&echoes);
            let task = ratbot_node::inline::spawn(async move {
                loop {
                    let (msg, _) = sub.recv().await;
                    let now = Instant::now();
                    lock(&e).echo(&msg, now);
                }
            });
            (None, None, Some(task))
        }
    };
    let mut rate = Rate::new(hz);
    let mut sent_counted = 0u64;
    let give_up = Instant::now() + Duration::from_secs(20) + warmup + duration;
    loop {
        tokio::select! {
            _ = shutdown.wait() => break,
            _ = rate.tick() => {
                let now = Instant::now();
                let mut e = lock(&echoes);
                if let Some(t0) = e.first_echo {
                    let since = now.duration_since(t0);
                    if since >= warmup + duration {
                        println!("{}", crate::cpu::WINDOW_END);
                        break;
                    }
                    if since >= warmup && e.counting_from.is_none() {
                        e.counting_from = Some(e.seq);
                        // The suite samples the pong's CPU on these lines.
                        println!("{}", crate::cpu::WINDOW_START);
                    }
                } else if now > give_up {
                    anyhow::bail!("no echo from bench_pong within 20 s");
                }
                e.seq += 1;
                let seq = e.seq;
                e.sent_at[(seq as usize) % RING] = Some(Instant::now());
                if e.counting_from.is_some() {
                    sent_counted += 1;
                }
                // Not under the lock: a listener may be timing an echo meanwhile.
                drop(e);
                if let Err(err) = publ.publish(imu_sample(seq)) {
                    tracing::warn!("{err}");
                }
            }
            (msg, _) = recv_or_never(sub.as_ref()) => {
                lock(&echoes).echo(&msg, Instant::now());
            }
        }
    }
    drop(listener);
    if let Some(task) = inline {
        task.abort();
    }
    drop((publ, sub));
    node.close().await;
    let rtts = std::mem::take(&mut lock(&echoes).rtts);
    let rtt = Summary::of(&rtts);
    Ok(PingResult {
        rtt,
        sent: sent_counted,
        lost: sent_counted.saturating_sub(rtt.count as u64),
    })
}
