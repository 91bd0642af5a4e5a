//! Heavy and hostile input across the graph, through DDS with a peer of ours (run inside
//! `launch-scripts/netns-run`).
//!
//! - a 5 s flood of valid `/gait/command`s as fast as the peer can publish: the gait and
//!   the spine keep their rates and their memory (RSS before/after printed);
//! - oversized samples on every topic a node subscribes to: refused before decoding, every
//!   node alive, every output channel still delivering to subscribers that were there
//!   before.

use std::sync::Arc;
use std::time::{Duration, Instant};

use ratbot_node::ratbot_msgs::RosMessage;
use ratbot_node::ratbot_msgs::diagnostic_msgs::DiagnosticArray;
use ratbot_node::ratbot_msgs::ratbot::{GaitCommand, GaitState, SpineState};
use ratbot_node::ratbot_msgs::sensor_msgs::JointState;
use ratbot_node::{RatNode, TypedSubscription, qos};
use ratbot_system_tests::{
    NodeProcess, client, domains, publish_until, publish_until_settled, recv_until,
};
use serde::Serialize;

const WAIT: Duration = Duration::from_secs(20);

/// The tests of this file load the machine on purpose: one at a time.
static SERIAL: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());
const MB: f64 = 1024.0 * 1024.0;

fn cmd(f: f64, controller: u8, a: f64) -> GaitCommand {
    GaitCommand {
        stride_frequency: f,
        controller,
        spine_amplitude: a,
    }
}

/// Publishes `c` until `done` holds on `/gait/state` and `/spine/state`.
async fn command_both(
    node: &mut RatNode,
    c: GaitCommand,
    gait_ok: impl Fn(&GaitState) -> bool,
    spine_ok: impl Fn(&SpineState) -> bool,
) {
    let p = node
        .publisher::<GaitCommand>("/gait/command", qos::reliable())
        .unwrap();
    let gs = node
        .subscription::<GaitState>("/gait/state", qos::reliable())
        .unwrap();
    let ss = node
        .subscription::<SpineState>("/spine/state", qos::reliable())
        .unwrap();
    let (mut g, mut s) = (false, false);
    let taken = publish_until_settled(
        &p,
        || c.clone(),
        WAIT,
        async || {
            g |= recv_until(&gs, Duration::from_millis(50), &gait_ok)
                .await
                .is_some();
            s |= recv_until(&ss, Duration::from_millis(50), &spine_ok)
                .await
                .is_some();
            g && s
        },
    )
    .await;
    assert!(taken, "command {c:?} not taken: gait {g}, spine {s}");
}

/// Publishes as fast as the writer takes them for `secs`; returns how many it took.
async fn flood(
    p: &ratbot_node::TypedPublisher<GaitCommand>,
    secs: f64,
    mut next: impl FnMut(u64) -> GaitCommand,
) -> u64 {
    let end = Instant::now() + Duration::from_secs_f64(secs);
    let mut sent = 0u64;
    let mut i = 0u64;
    while Instant::now() < end {
        // A full send window refuses at once (`WhenFull::Fail`): count only what went out.
        if p.publish(next(i)).is_ok() {
            sent += 1;
        } else {
            tokio::time::sleep(Duration::from_micros(200)).await;
        }
        i += 1;
        if i.is_multiple_of(64) {
            tokio::task::yield_now().await;
        }
    }
    sent
}

/// The latest of a few counters the gait and the spine put in their `/diagnostics`.
#[derive(Debug, Clone, Copy, Default)]
struct NodeCounters {
    gait_missed_ticks: u64,
    spine_answered: u64,
    updates: u64,
}

fn watch_counters(sub: TypedSubscription<DiagnosticArray>) -> Arc<std::sync::Mutex<NodeCounters>> {
    let out = Arc::new(std::sync::Mutex::new(NodeCounters::default()));
    let o = Arc::clone(&out);
    tokio::spawn(async move {
        loop {
            let (d, _) = sub.recv().await;
            let value = |node: &str, key: &str| {
                d.status
                    .iter()
                    .filter(|s| s.name.starts_with(node))
                    .flat_map(|s| s.values.iter())
                    .find(|kv| kv.key == key)
                    .and_then(|kv| kv.value.parse::<u64>().ok())
            };
            if let Ok(mut c) = o.lock() {
                if let Some(v) = value("ratbot_gait", "missed_ticks") {
                    c.gait_missed_ticks = v;
                    c.updates += 1;
                }
                if let Some(v) = value("ratbot_spine", "gait_states_answered") {
                    c.spine_answered = v;
                    c.updates += 1;
                }
            }
        }
    });
    out
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_command_flood_keeps_rates_and_memory() {
    let _serial = SERIAL.lock().await;
    let domain = domains::HOSTILE_COMMAND_FLOOD;
    let mut gait = NodeProcess::start("ratbot-gait", domain, &["--stride-frequency", "1.3"]);
    let mut spine = NodeProcess::start("ratbot-spine", domain, &["--controller", "balance-spine"]);
    let mut c = client("t_flood", domain);
    command_both(
        &mut c,
        cmd(1.3, GaitCommand::BALANCE_SPINE, 0.3),
        |g| g.stride_frequency == 1.3,
        |s| s.amplitude == 0.3,
    )
    .await;
    let counters = watch_counters(
        c.subscription::<DiagnosticArray>("/diagnostics", qos::diagnostics())
            .unwrap(),
    );
    // The flood comes from a participant of its own (its own DDS threads).
    let mut flooder = client("t_flooder", domain);
    let p = flooder
        .publisher::<GaitCommand>("/gait/command", qos::reliable())
        .unwrap();
    let _ = p.wait_for_subscribers(flooder.ros_node(), 2, WAIT).await;
    tokio::time::sleep(Duration::from_secs(3)).await;

    // One phase: (what, commands sent, seconds, gait ticks/s, spine answers/s, RSS growth
    // of gait and spine in bytes). Counters come from the nodes' own diagnostics (once a
    // second), so a snapshot waits for the next update.
    async fn snapshot(
        counters: &std::sync::Mutex<NodeCounters>,
        gait: &NodeProcess,
        spine: &NodeProcess,
    ) -> (NodeCounters, Instant, u64, u64) {
        let seen = counters.lock().map(|c| c.updates).unwrap_or(0);
        let deadline = Instant::now() + WAIT;
        loop {
            let c = counters.lock().map(|c| *c).unwrap_or_default();
            if c.updates >= seen + 2 || Instant::now() > deadline {
                return (c, Instant::now(), gait.rss_bytes(), spine.rss_bytes());
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }
    let mut phases = Vec::new();
    for phase in ["quiet", "the same command", "changing commands"] {
        let (c0, t0, g0, s0) = snapshot(&counters, &gait, &spine).await;
        let sent = match phase {
            "quiet" => {
                tokio::time::sleep(Duration::from_secs(5)).await;
                0
            }
            "the same command" => {
                flood(&p, 5.0, |_| cmd(1.3, GaitCommand::BALANCE_SPINE, 0.3)).await
            }
            _ => {
                flood(&p, 5.0, |i| {
                    let k = (i % 2) as f64;
                    cmd(1.3 + 0.1 * k, GaitCommand::BALANCE_SPINE, 0.3 - 0.05 * k)
                })
                .await
            }
        };
        let flood_secs = t0.elapsed().as_secs_f64();
        let (c1, t1, g1, s1) = snapshot(&counters, &gait, &spine).await;
        let secs = (t1 - t0).as_secs_f64();
        let ticks = 200.0 - (c1.gait_missed_ticks - c0.gait_missed_ticks) as f64 / secs;
        let answers = (c1.spine_answered - c0.spine_answered) as f64 / secs;
        phases.push((phase, sent, flood_secs, ticks, answers, g0, g1, s0, s1));
    }
    let mut report = Vec::new();
    for (phase, sent, fs, ticks, answers, g0, g1, s0, s1) in &phases {
        report.push(format!(
            "{phase}: {sent} commands in {fs:.1} s ({:.0}/s); gait {ticks:.0} ticks/s, spine {answers:.0} answers/s; RSS gait {:.1} -> {:.1} MB ({:+.2}), spine {:.1} -> {:.1} MB ({:+.2})",
            *sent as f64 / fs,
            *g0 as f64 / MB,
            *g1 as f64 / MB,
            (*g1 as f64 - *g0 as f64) / MB,
            *s0 as f64 / MB,
            *s1 as f64 / MB,
            (*s1 as f64 - *s0 as f64) / MB,
        ));
    }
    let report = report.join("\n");
    eprintln!("{report}");
    gait.assert_running();
    spine.assert_running();
    let (_, same, ..) = phases[1];
    assert!(
        same > 2_000,
        "the peer reached only {same} commands\n{report}"
    );
    let (_, _, _, quiet_ticks, quiet_answers, ..) = phases[0];
    for (phase, _, _, ticks, answers, g0, g1, s0, s1) in &phases[1..] {
        // Memory: a flood may cost some allocator slack, not the ~1 KB per command it
        // used to (23 MB in the gait, 43 MB in the spine for 26,400 commands). Since the
        // DDS event loop runs on the node's runtime and moves out under a flood, the
        // slack comes once, in one of the two flood phases, and at 11,000-13,500
        // commands a second it reached 3.4-4.0 MB in the spine at f26292d (3 runs,
        // 2026-12-24) and 4.6 MB in a CI run.
        const BOUND: f64 = 8.0 * MB;
        let (dg, ds) = (*g1 as f64 - *g0 as f64, *s1 as f64 - *s0 as f64);
        assert!(
            dg < BOUND,
            "{phase}: gait RSS grew {:.1} MB\n{report}",
            dg / MB
        );
        assert!(
            ds < BOUND,
            "{phase}: spine RSS grew {:.1} MB\n{report}",
            ds / MB
        );
        // Rates from the nodes' own counters. Loose floors: this is a functional check
        // (the nodes go on working through the flood) on a 2-core machine that also runs
        // the flooder, not a benchmark; the README quotes measured rates.
        assert!(
            *ticks >= 0.5 * quiet_ticks,
            "{phase}: gait tick rate fell\n{report}"
        );
        assert!(
            *answers >= 0.25 * quiet_answers,
            "{phase}: spine answer rate fell\n{report}"
        );
    }
    // Logs: the same command logs nothing; changes are logged at most about once a second.
    let logged = gait.log_text().matches("stride frequency").count();
    assert!(
        logged <= 15,
        "gait logged {logged} frequency lines\n{report}"
    );
    let logged = spine.log_text().matches("spine commanded").count()
        + spine.log_text().matches("set by parameter").count();
    assert!(logged <= 15, "spine logged {logged} change lines\n{report}");
    drop(p);
    flooder.close().await;
}

/// A message of the same ROS type name whose bytes are far too large for the topic.
#[derive(Serialize, Clone)]
struct Blob {
    bytes: Vec<u8>,
}

fn joint_flood(n: usize) -> JointState {
    JointState {
        name: (0..n).map(|i| format!("no_such_joint_{i:06}")).collect(),
        position: vec![0.0; n],
        ..Default::default()
    }
}

fn has_status(d: &DiagnosticArray, node: &str) -> bool {
    d.status.iter().any(|s| s.name.starts_with(node))
}

/// Every output a node sends reaches a subscriber that was there before the hostile
/// input, within `WAIT`.
async fn outputs_still_flow(
    states: &TypedSubscription<GaitState>,
    spine_states: &TypedSubscription<SpineState>,
    joints: &TypedSubscription<JointState>,
    diags: &TypedSubscription<DiagnosticArray>,
    when: &str,
) {
    for (what, ok) in [
        (
            "/gait/state",
            recv_until(states, WAIT, |_| true).await.is_some(),
        ),
        (
            "/spine/state",
            recv_until(spine_states, WAIT, |_| true).await.is_some(),
        ),
        (
            "/joint_states",
            recv_until(joints, WAIT, |_| true).await.is_some(),
        ),
    ] {
        assert!(ok, "{when}: no {what}");
    }
    for node in ["ratbot_gait", "ratbot_spine", "ratbot_mock"] {
        assert!(
            recv_until(diags, WAIT, |d| has_status(d, node))
                .await
                .is_some(),
            "{when}: no /diagnostics from {node}"
        );
    }
}

type Sizes = Arc<std::sync::Mutex<std::collections::BTreeMap<String, usize>>>;

/// Records the largest serialized message seen per `key(message)`.
fn track<M>(sizes: &Sizes, sub: TypedSubscription<M>, key: impl Fn(&M) -> String + Send + 'static)
where
    M: serde::de::DeserializeOwned + Serialize + Send + Sync + 'static,
{
    let sizes = Arc::clone(sizes);
    tokio::spawn(async move {
        loop {
            let (m, _) = sub.recv().await;
            let n = ratbot_node::ratbot_msgs::cdr::to_cdr(&m)
                .map(|b| b.len())
                .unwrap_or(0);
            if let Ok(mut s) = sizes.lock() {
                let e = s.entry(key(&m)).or_insert(0);
                *e = (*e).max(n);
            }
        }
    });
}

/// Watches every topic the graph publishes, with subscriptions that take anything up to
/// 16 MiB, and keeps the largest message per topic (and per node on `/diagnostics` and
/// `/rosout`).
fn watch_sizes(c: &mut RatNode) -> Sizes {
    use ratbot_node::ratbot_msgs::{nav_msgs::Odometry, sensor_msgs::Imu};
    use ratbot_node::ros2_client::{Log, MessageTypeName};
    let sizes: Sizes = Arc::default();
    let big = 16 << 20;
    let r = qos::reliable;
    track(
        &sizes,
        c.subscription_limited::<GaitState>("/gait/state", r(), big)
            .unwrap(),
        |_| "/gait/state (gait)".into(),
    );
    track(
        &sizes,
        c.subscription_limited::<SpineState>("/spine/state", r(), big)
            .unwrap(),
        |_| "/spine/state (spine)".into(),
    );
    track(
        &sizes,
        c.subscription_limited::<JointState>("/joint_commands", r(), big)
            .unwrap(),
        |m| {
            let from = match m.name.first().map(String::as_str) {
                Some(n) if n.starts_with("no_such_joint") => "the hostile peer",
                _ if m.name.len() > 1 => "gait",
                _ => "spine",
            };
            format!("/joint_commands ({from})")
        },
    );
    track(
        &sizes,
        c.subscription_limited::<JointState>("/joint_states", r(), big)
            .unwrap(),
        |_| "/joint_states (mock)".into(),
    );
    track(
        &sizes,
        c.subscription_limited::<Imu>("/imu/data", qos::sensor_data(), big)
            .unwrap(),
        |_| "/imu/data (mock)".into(),
    );
    track(
        &sizes,
        c.subscription_limited::<Odometry>("/sim/odom", qos::sensor_data(), big)
            .unwrap(),
        |_| "/sim/odom (mock)".into(),
    );
    track(
        &sizes,
        c.subscription_limited::<DiagnosticArray>("/diagnostics", r(), big)
            .unwrap(),
        |d| {
            let node = d
                .status
                .first()
                .and_then(|s| s.name.split(':').next())
                .unwrap_or("?");
            format!("/diagnostics ({node})")
        },
    );
    let logs = c
        .subscription_typed_limited::<Log>(
            "/rosout",
            MessageTypeName::new("rcl_interfaces", "Log"),
            qos::reliable(),
            big,
        )
        .unwrap();
    track(&sizes, logs, |l| format!("/rosout ({})", l.name));
    sizes
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn oversized_samples_are_refused_and_every_channel_keeps_delivering() {
    let _serial = SERIAL.lock().await;
    let domain = domains::HOSTILE_OVERSIZED;
    let mut gait = NodeProcess::start("ratbot-gait", domain, &["--stride-frequency", "1.3"]);
    let mut spine = NodeProcess::start("ratbot-spine", domain, &[]);
    let mut mock = NodeProcess::start("ratbot-mock", domain, &[]);
    let mut c = client("t_oversized", domain);
    // Subscribers that are there before the hostile input.
    let states = c
        .subscription::<GaitState>("/gait/state", qos::reliable())
        .unwrap();
    let spine_states = c
        .subscription::<SpineState>("/spine/state", qos::reliable())
        .unwrap();
    let joints = c
        .subscription::<JointState>("/joint_states", qos::reliable())
        .unwrap();
    let diags = c
        .subscription_limited::<DiagnosticArray>("/diagnostics", qos::diagnostics(), 1 << 20)
        .unwrap();
    let sizes = watch_sizes(&mut c);
    outputs_still_flow(&states, &spine_states, &joints, &diags, "before").await;

    // Oversized on every subscribed topic: /gait/command (gait, spine), /gait/state
    // (spine), /joint_commands (mock: a valid JointState naming 5,000 or 100,000 joints,
    // 140 kB and 2.8 MB). Each once over the topic's limit (refused before decoding and
    // counted) and once over the 1 MiB reassembly limit (dropped by rustdds on its first
    // fragment, with one WARN line).
    let over_topic_limit = Blob {
        bytes: vec![7; 200_000],
    };
    let over_reassembly_limit = Blob {
        bytes: vec![7; 3 << 20],
    };
    let cmd_pub = c
        .publisher_typed::<Blob>(
            "/gait/command",
            GaitCommand::message_type_name(),
            qos::reliable(),
        )
        .unwrap();
    let state_pub = c
        .publisher_typed::<Blob>(
            "/gait/state",
            GaitState::message_type_name(),
            qos::reliable(),
        )
        .unwrap();
    let joint_pub = c
        .publisher::<JointState>("/joint_commands", qos::reliable())
        .unwrap();
    let _ = cmd_pub.wait_for_subscribers(c.ros_node(), 2, WAIT).await;
    let _ = state_pub.wait_for_subscribers(c.ros_node(), 1, WAIT).await;
    let _ = joint_pub.wait_for_subscribers(c.ros_node(), 1, WAIT).await;
    let (joints_140k, joints_2m8) = (joint_flood(5_000), joint_flood(100_000));
    for _ in 0..3 {
        for big in [&over_topic_limit, &over_reassembly_limit] {
            cmd_pub.publish(big.clone()).unwrap();
            state_pub.publish(big.clone()).unwrap();
        }
        joint_pub.publish(joints_140k.clone()).unwrap();
        joint_pub.publish(joints_2m8.clone()).unwrap();
        tokio::time::sleep(Duration::from_millis(500)).await;
    }

    // Each node counts what it refused (seen in its diagnostics) ...
    let counted = |d: &DiagnosticArray, node: &str, key: &str| {
        d.status.iter().any(|s| {
            s.name.starts_with(node) && s.values.iter().any(|kv| kv.key == key && kv.value != "0")
        })
    };
    for (node, key) in [
        ("ratbot_gait", "oversized_command_samples"),
        ("ratbot_spine", "oversized_commands"),
        ("ratbot_spine", "oversized_gait_states"),
        ("ratbot_mock", "oversized_command_samples"),
    ] {
        assert!(
            recv_until(&diags, WAIT, |d| counted(d, node, key))
                .await
                .is_some(),
            "{node} does not count oversized samples ({key})"
        );
    }
    // A /joint_commands under the size limit naming 200 joints the mock does not have:
    // refused, and summarised in a status of bounded size.
    // Published until the summary shows: on a loaded machine the huge samples above can
    // still hold the writer's queue for a while, and the mock reports at most one
    // refusal per 200 ms.
    let summary = publish_until(
        &joint_pub,
        || joint_flood(200),
        &diags,
        Duration::from_secs(1),
        WAIT,
        |d| {
            d.status.iter().any(|s| {
                s.name == "ratbot_mock: joint_commands" && s.message.contains("200 joints")
            })
        },
    )
    .await
    .expect("no refusal summary from the mock");
    let status = summary
        .status
        .iter()
        .find(|s| s.name == "ratbot_mock: joint_commands")
        .unwrap();
    let named = status.values.iter().find(|kv| kv.key == "joints").unwrap();
    eprintln!(
        "mock's refusal: {} | joints = {}",
        status.message, named.value
    );
    assert!(
        named.value.starts_with("200: no_such_joint_000000, "),
        "{}",
        named.value
    );
    assert!(named.value.ends_with(" and 195 more"), "{}", named.value);
    assert!(status.message.len() <= ratbot_node::diagnostics::MAX_MESSAGE_BYTES);
    // ... and every channel still delivers to the subscribers that were there before,
    // several seconds on.
    tokio::time::sleep(Duration::from_secs(3)).await;
    outputs_still_flow(&states, &spine_states, &joints, &diags, "after").await;
    let mut largest = 0usize;
    let deadline = Instant::now() + Duration::from_secs(3);
    while Instant::now() < deadline {
        if let Ok((d, _)) = tokio::time::timeout(Duration::from_millis(200), diags.recv()).await {
            largest = largest.max(ratbot_node::ratbot_msgs::cdr::to_cdr(&d).unwrap().len());
        }
    }
    eprintln!("largest /diagnostics message after the hostile input: {largest} bytes");
    assert!(largest <= ratbot_node::diagnostics::MAX_ARRAY_BYTES);
    // A valid command from a peer that joins now still works.
    let mut late = client("t_oversized_late", domain);
    command_both(
        &mut late,
        cmd(2.1, GaitCommand::SPINE, 0.2),
        |g| g.stride_frequency == 2.1,
        |s| s.controller == GaitCommand::SPINE && s.amplitude == 0.2,
    )
    .await;
    gait.assert_running();
    spine.assert_running();
    mock.assert_running();
    let sizes = sizes.lock().unwrap().clone();
    eprintln!("largest message sent, serialized bytes (CDR with its 4-byte header):");
    for (what, n) in &sizes {
        eprintln!("  {what}: {n}");
        if what.starts_with("/diagnostics") {
            assert!(
                *n <= ratbot_node::diagnostics::MAX_ARRAY_BYTES,
                "{what}: {n} bytes"
            );
        }
        if what.starts_with("/rosout") {
            assert!(
                *n <= ratbot_node::bounded::MAX_LOG_BYTES + 1024,
                "{what}: {n} bytes"
            );
        }
    }
    for p in [&gait, &spine, &mock] {
        let log = p.log_text();
        let longest = log.lines().map(str::len).max().unwrap_or(0);
        assert!(
            longest <= ratbot_node::bounded::MAX_LOG_BYTES + 64,
            "{}: a {longest}-byte log line",
            p.name
        );
    }
}

/// A status array of about `bytes` bytes (one long message).
fn diag_of(bytes: usize, seq: usize) -> DiagnosticArray {
    use ratbot_node::ratbot_msgs::diagnostic_msgs::DiagnosticStatus;
    DiagnosticArray {
        status: vec![DiagnosticStatus {
            name: format!("peer: {seq}"),
            message: "x".repeat(bytes),
            ..Default::default()
        }],
        ..Default::default()
    }
}

/// A peer (this test) sends one huge sample (12 MB, thousands of fragments) on a
/// reliable topic between small ones, while the reader of ours (`ratbot-ctl echo
/// /diagnostics`, another process) is stopped for half a second, so that most fragments
/// are lost and must be repaired, as on a loaded machine: the reader goes on receiving
/// the small ones that follow (the huge one is over its limit and is dropped).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_reader_survives_a_huge_fragmented_sample() {
    let _serial = SERIAL.lock().await;
    let domain = domains::HOSTILE_HUGE_FRAGMENTED;
    let mut peer = client("t_huge_peer", domain);
    let p = peer
        .publisher::<DiagnosticArray>("/diagnostics", qos::reliable_blocking())
        .unwrap();
    let echo = NodeProcess::start("ratbot-ctl", domain, &["echo", "/diagnostics"]);
    assert!(p.wait_for_subscribers(peer.ros_node(), 1, WAIT).await);
    let count_after = |cutoff: usize| {
        echo.log_text()
            .lines()
            .filter_map(|l| l.split("peer: ").nth(1))
            .filter_map(|r| r.split('"').next().and_then(|n| n.parse::<usize>().ok()))
            .filter(|n| *n >= cutoff)
            .count()
    };
    let mut seq = 0;
    let deadline = Instant::now() + WAIT;
    while count_after(0) == 0 {
        p.publish(diag_of(100, seq)).unwrap();
        seq += 1;
        tokio::time::sleep(Duration::from_millis(50)).await;
        assert!(
            Instant::now() < deadline,
            "no small sample before the huge one"
        );
    }
    let t = Instant::now();
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(echo.pid() as i32, libc::SIGSTOP) };
    let huge = p.publish(diag_of(12_000_000, 1_000_000));
    tokio::time::sleep(Duration::from_millis(500)).await;
    unsafe { libc::kill(echo.pid() as i32, libc::SIGCONT) };
    let cutoff = seq;
    let sent_after = 200;
    for _ in 0..sent_after {
        let _ = p.publish(diag_of(100, seq));
        seq += 1;
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    tokio::time::sleep(Duration::from_secs(2)).await;
    let got = count_after(cutoff);
    let errors = echo.log_text().matches("from_base_and_set").count();
    eprintln!(
        "huge sample written: {}; {got} of {sent_after} small samples after it received in {:.1} s; {errors} from_base_and_set errors in the reader's log",
        huge.is_ok(),
        t.elapsed().as_secs_f64()
    );
    assert!(
        got >= sent_after / 2,
        "the channel stopped delivering after a huge sample: {got} of {sent_after}"
    );
}

/// One RTPS message holding one DATA_FRAG submessage (RTPS 2.4, 8.3.7.3, little endian):
/// fragment `frag` (1-based) of `frag_size` bytes of a sample that claims `sample_size`.
fn data_frag(
    writer: [u8; 16],
    reader_entity: [u8; 4],
    sn: i64,
    frag: u32,
    frag_size: u16,
    sample_size: u32,
) -> Vec<u8> {
    let mut m = Vec::new();
    m.extend_from_slice(b"RTPS");
    m.extend_from_slice(&[2, 4, 0x01, 0x12]);
    m.extend_from_slice(&writer[..12]);
    let mut body = Vec::new();
    body.extend_from_slice(&0u16.to_le_bytes()); // extraFlags
    body.extend_from_slice(&28u16.to_le_bytes()); // octetsToInlineQos
    body.extend_from_slice(&reader_entity);
    body.extend_from_slice(&writer[12..]);
    body.extend_from_slice(&((sn >> 32) as i32).to_le_bytes());
    body.extend_from_slice(&(sn as u32).to_le_bytes());
    body.extend_from_slice(&frag.to_le_bytes());
    body.extend_from_slice(&1u16.to_le_bytes()); // fragmentsInSubmessage
    body.extend_from_slice(&frag_size.to_le_bytes());
    body.extend_from_slice(&sample_size.to_le_bytes());
    if frag == 1 {
        body.extend_from_slice(&[0, 1, 0, 0]); // CDR_LE encapsulation
        body.resize(body.len() + frag_size as usize - 4, 0xAB);
    } else {
        body.resize(body.len() + frag_size as usize, 0xAB);
    }
    m.push(0x16); // DATA_FRAG
    m.push(0x01); // little endian
    m.extend_from_slice(&(body.len() as u16).to_le_bytes());
    m.extend_from_slice(&body);
    m
}

/// A hostile machine sends forged DATA_FRAGs straight to the gait's `/gait/command`
/// reader: samples that claim 1 GiB (from a writer the gait never matched, and from one
/// it did), and a sample under the limit whose fragments keep coming and never complete.
/// The gait allocates none of the huge ones, holds a bounded amount for the endless one,
/// and goes on following valid commands.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn forged_fragments_allocate_nothing_and_the_node_goes_on() {
    let _serial = SERIAL.lock().await;
    let domain = domains::HOSTILE_FORGED_FRAGMENTS;
    let mut gait = NodeProcess::start("ratbot-gait", domain, &["--stride-frequency", "1.3"]);
    let mut c = client("t_forged", domain);
    let states = c
        .subscription::<GaitState>("/gait/state", qos::reliable())
        .unwrap();
    let p = c
        .publisher::<GaitCommand>("/gait/command", qos::reliable())
        .unwrap();
    assert!(p.wait_for_subscribers(c.ros_node(), 1, WAIT).await);
    let dp = c.context().domain_participant();
    let reader = dp
        .discovered_readers()
        .into_iter()
        .find(|r| r.subscription_topic_data.topic_name() == "rt/gait/command")
        .expect("the gait's /gait/command reader is discovered");
    let target = reader
        .reader_proxy
        .unicast_locator_list
        .iter()
        .filter(|l| l.is_udp())
        .map(|l| std::net::SocketAddr::from(*l))
        .find(|a| a.is_ipv4())
        .expect("an IPv4 unicast locator");
    let reader_entity = reader.reader_proxy.remote_reader_guid.to_bytes();
    let reader_entity: [u8; 4] = reader_entity[12..].try_into().unwrap();
    let matched = p.raw().guid().to_bytes();
    let mut forged = matched;
    forged[..12].copy_from_slice(b"hostile-peer");
    let sock = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    tokio::time::sleep(Duration::from_secs(1)).await;
    let rss0 = gait.rss_bytes();
    // 200 samples of 1 GiB from each writer: unpatched, each first fragment allocated and
    // zeroed its 1 GiB (128 kept per writer).
    for k in 0..200i64 {
        for (w, base) in [(forged, 1_000_000i64), (matched, 2_000_000)] {
            sock.send_to(
                &data_frag(w, reader_entity, base + k, 1, 1024, 1 << 30),
                target,
            )
            .unwrap();
        }
        if k % 20 == 0 {
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
    }
    // An endless sample under the 1 MiB limit: 900 kB, fragments 1..879 of 880 for 2 s.
    for f in 1..880u32 {
        sock.send_to(
            &data_frag(matched, reader_entity, 3_000_000, f, 1024, 900_000),
            target,
        )
        .unwrap();
        if f % 40 == 0 {
            tokio::time::sleep(Duration::from_millis(90)).await;
        }
    }
    tokio::time::sleep(Duration::from_secs(1)).await;
    let rss1 = gait.rss_bytes();
    eprintln!(
        "gait RSS {:.1} MB before 400 forged 1 GiB samples and an endless 900 kB one, {:.1} MB after",
        rss0 as f64 / MB,
        rss1 as f64 / MB
    );
    gait.assert_running();
    assert!(
        (rss1 as f64 - rss0 as f64) < 16.0 * MB,
        "the gait grew {:.1} MB",
        (rss1 as f64 - rss0 as f64) / MB
    );
    // Still following valid commands from the writer whose identity was forged.
    let followed = publish_until(
        &p,
        || cmd(2.3, GaitCommand::BALANCE_SPINE, 0.3),
        &states,
        Duration::from_millis(100),
        WAIT,
        |s| s.stride_frequency == 2.3,
    )
    .await;
    assert!(
        followed.is_some(),
        "the gait no longer follows /gait/command"
    );
    let warned = gait.log_text().matches("over the limit").count();
    assert!(warned >= 1, "no WARN about the dropped samples");
    assert!(
        warned <= 5,
        "{warned} WARN lines for 200 dropped samples in about 3 s"
    );
}
