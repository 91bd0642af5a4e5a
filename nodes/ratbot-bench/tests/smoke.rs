//! Smoke test of the benchmark suite: one short run of every part (round trip with the pong
//! in a task and as a listener, ddsperf if installed, the gait -> spine -> consumer chain at
//! 200 and 500 Hz, RSS/CPU, loop jitter) must finish and print sane numbers. No timing thresholds: the machine is shared, so
//! this only keeps the benchmark from rotting; `launch-scripts/bench-latency.sh` measures.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::Command;

use ratbot_node::testing::{NodeCommand, Sink, require_netns};

/// ROS_DOMAIN_ID of this test (from the test kit's table).
const DOMAIN: u16 = ratbot_node::testing::domains::BENCH_SMOKE;
/// SCHED_FIFO priority of the real-time pass.
const RT_PRIORITY: u8 = 10;

fn bin_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_ratbot-bench"))
        .parent()
        .expect("target/<profile>")
        .to_path_buf()
}

fn ddsperf_installed() -> bool {
    Command::new("ddsperf").arg("help").output().is_ok()
}

#[test]
fn quick_suite_prints_sane_numbers() {
    require_netns();
    for bin in ["ratbot-gait", "ratbot-spine"] {
        assert!(
            bin_dir().join(bin).exists(),
            "{bin} is not built: run the tests with launch-scripts/test.sh (it builds every binary first)"
        );
    }
    // The SCHED_FIFO pass too where it is permitted (root, as in CI).
    let rt = ratbot_node::realtime::permitted(RT_PRIORITY);
    if !rt {
        eprintln!("SCHED_FIFO is not permitted here: the rt_ pass is skipped");
    }
    let rt_arg = if rt { RT_PRIORITY } else { 0 }.to_string();
    let out = NodeCommand::new("ratbot-bench", DOMAIN, env!("CARGO_BIN_EXE_ratbot-bench"))
        .args([
            "run",
            "--quick",
            "--domain",
            &DOMAIN.to_string(),
            "--rt-priority",
            &rt_arg,
        ])
        .stdout(Sink::Piped)
        .stderr(Sink::Piped)
        .spawn()
        .wait_output()
        .expect("run ratbot-bench");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "ratbot-bench failed:\n{stdout}\n{stderr}"
    );
    let last = stdout.lines().last().expect("a summary line");
    assert!(
        last.starts_with("bench "),
        "last line is the summary: {last}"
    );
    let kv: BTreeMap<&str, f64> = last
        .split_whitespace()
        .filter_map(|w| {
            let (k, v) = w.split_once('=')?;
            Some((k, v.parse().ok()?))
        })
        .collect();
    let positive = |k: &str| {
        let v = kv.get(k).copied().unwrap_or(f64::NAN);
        assert!(v.is_finite() && v > 0.0, "{k} = {v} in: {last}");
    };
    for k in [
        "rtt_p50_us",
        "rtt_p99_us",
        "rtt_n",
        "listener_rtt_p50_us",
        "listener_rtt_n",
        "inline_rtt_p50_us",
        "inline_rtt_n",
        "chain_p50_us_200hz",
        "chain_p99_us_500hz",
        "chain_n_200hz",
        "chain_n_500hz",
        "gait_ticks_200hz",
        "gait_ticks_500hz",
        "rss_mb_gait_200hz",
        "rss_mb_spine_200hz",
        "rss_mb_consumer_200hz",
        "max_rss_mb",
    ] {
        positive(k);
        if rt {
            positive(&format!("rt_{k}"));
        }
    }
    assert!(kv["rtt_p50_us"] <= kv["rtt_p99_us"]);
    // Where a process's CPU clock cannot be read, CPU counts in 10 ms ticks, and a 1 s
    // window may hold none of ddsperf's.
    let counted = |k: &str| {
        let v = kv.get(k).copied().unwrap_or(f64::NAN);
        assert!(v.is_finite() && v >= 0.0, "{k} = {v} in: {last}");
    };
    counted("cpu_pct_gait_200hz");
    counted("cpu_us_per_msg");
    counted("listener_cpu_us_per_msg");
    counted("inline_cpu_us_per_msg");
    if ddsperf_installed() {
        positive("ddsperf_rtt_p50_us");
        positive("rtt_p50_ratio");
        positive("listener_rtt_p50_ratio");
        positive("inline_rtt_p50_ratio");
        counted("ddsperf_cpu_us_per_msg");
        // ddsperf runs before and after our passes; the drift needs both CPU windows.
        if let Some(d) = kv.get("ddsperf_cpu_drift") {
            assert!(
                d.is_finite() && *d > 0.0,
                "ddsperf_cpu_drift = {d} in: {last}"
            );
        }
    } else {
        eprintln!("ddsperf not installed (apt-get install cyclonedds-tools): its part was skipped");
        assert!(stderr.contains("ddsperf not installed"), "{stderr}");
    }
}
