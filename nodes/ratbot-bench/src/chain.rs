//! Consumer end of the gait -> spine chain: subscribes `/gait/state` and `/joint_commands`
//! and, for every spine target, takes the latency from the gait stamp it carries (the
//! spine copies the gait state's stamp) to its arrival here, on the shared wall clock.
//!
//! The gait stamps a loop tick with the time it was due, and also publishes an extra state
//! exactly at each quarter stride; that one is stamped at the boundary but sent with the
//! next tick, so its "latency" includes up to one period of waiting by design. Extras are
//! told apart (a state followed by another less than 0.9 periods later) and reported
//! separately.

use std::collections::HashSet;
use std::time::{Duration, Instant};

use anyhow::Result;
use ratbot_node::clock::wall_ns;
use ratbot_node::ratbot_msgs::ratbot::GaitState;
use ratbot_node::ratbot_msgs::sensor_msgs::JointState;
use ratbot_node::{NodeArgs, NodeBuilder, Shutdown, qos};

use crate::stats::Summary;

/// What the consumer measured.
#[derive(Debug, Clone)]
pub struct ChainResult {
    /// Spine targets of tick states: gait stamp -> arrival here.
    pub tick: Summary,
    /// Spine targets of the quarter-stride extra states.
    pub extra: Summary,
    /// Gait states that never got a spine target.
    pub unmatched: usize,
}

/// Runs until SIGINT/SIGTERM (or `max` elapses), counting after `warmup` from the first target.
pub async fn consume(
    args: &NodeArgs,
    period: Duration,
    warmup: Duration,
    max: Duration,
) -> Result<ChainResult> {
    let mut node = NodeBuilder::new("bench_chain")
        .args(args)
        .rosout(false)
        .build()?;
    let states = node.subscription::<GaitState>("/gait/state", qos::reliable())?;
    let joints = node.subscription::<JointState>("/joint_commands", qos::reliable())?;
    let shutdown = Shutdown::on_signals()?;
    let stop_at = tokio::time::Instant::now() + max;
    let extra_gap_ns = (period.as_nanos() as i64) * 9 / 10;
    let mut first: Option<Instant> = None;
    let mut last_state: Option<i64> = None;
    let mut extras: HashSet<i64> = HashSet::new();
    let mut state_stamps: HashSet<i64> = HashSet::new();
    let mut matched: HashSet<i64> = HashSet::new();
    let mut targets: Vec<(i64, i64)> = Vec::new(); // (stamp, latency) ns
    loop {
        tokio::select! {
            _ = shutdown.wait() => break,
            _ = tokio::time::sleep_until(stop_at) => break,
            (gs, _) = states.recv() => {
                let s = gs.header.stamp.to_nanos();
                if let Some(prev) = last_state
                    && s - prev < extra_gap_ns
                {
                    extras.insert(prev);
                }
                last_state = Some(s);
                if first.is_some_and(|t| t.elapsed() >= warmup) {
                    state_stamps.insert(s);
                }
            }
            (j, _) = joints.recv() => {
                let now = wall_ns();
                // The spine's target is the one joint named "spine"; the gait's are the legs.
                if j.name.len() != 1 || j.name[0] != "spine" {
                    continue;
                }
                let t0 = *first.get_or_insert_with(Instant::now);
                if t0.elapsed() < warmup {
                    continue;
                }
                let s = j.header.stamp.to_nanos();
                matched.insert(s);
                targets.push((s, now - s));
            }
        }
    }
    drop((states, joints));
    node.close().await;
    let (mut tick, mut extra) = (Vec::new(), Vec::new());
    for (s, lat) in targets {
        let us = lat as f64 / 1e3;
        if extras.contains(&s) {
            extra.push(us)
        } else {
            tick.push(us)
        }
    }
    // The last few states may still be in flight at shutdown; do not count those.
    let newest = state_stamps.iter().copied().max().unwrap_or(0);
    let grace = 50 * period.as_nanos() as i64;
    let unmatched = state_stamps
        .iter()
        .filter(|s| !matched.contains(s) && **s < newest - grace)
        .count();
    Ok(ChainResult {
        tick: Summary::of_us(&mut tick),
        extra: Summary::of_us(&mut extra),
        unmatched,
    })
}
