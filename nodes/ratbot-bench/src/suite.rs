//! The whole benchmark: round trip vs ddsperf, then the gait -> spine -> consumer chain at
//! each rate with every node's RSS/CPU and the gait loop jitter; repeated, with medians.
//!
//! Every node is a real process (this binary's `ping`/`pong`/`chain`, `ratbot-gait`,
//! `ratbot-spine`) started from `--bin-dir` with `ROS_DOMAIN_ID` set; the suite itself
//! opens no DDS participant.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use ratbot_node::testing::{NodeCommand, NodeProcess, Sink};

use crate::pingpong::QosKind;
use crate::stats::{Summary, median};
use crate::{cpu, ddsperf, procstat};

/// `/imu/data` as CDR (see `pingpong::imu_sample`), so ddsperf carries the same bytes.
pub const IMU_BYTES: usize = 320;

#[derive(Debug, Clone)]
pub struct SuiteOpts {
    pub repeats: usize,
    pub duration: Duration,
    pub warmup: Duration,
    pub domain: u16,
    pub bin_dir: PathBuf,
    pub qos: QosKind,
    pub rates: Vec<f64>,
    pub ddsperf: bool,
    pub stride_frequency: f64,
    /// Run everything a second time under SCHED_FIFO at this priority (`rt_` keys).
    pub rt_priority: Option<u8>,
}

/// One repeat's numbers, by key.
pub type Metrics = BTreeMap<String, f64>;

/// Runs every repeat, printing each as it ends, and returns the medians.
pub fn run(o: &SuiteOpts) -> Result<Metrics> {
    let mut all: Vec<Metrics> = Vec::new();
    for r in 0..o.repeats {
        let m = run_once(o).with_context(|| format!("repeat {}", r + 1))?;
        println!("repeat={} {}", r + 1, kv_line(&m));
        all.push(m);
    }
    let mut med = Metrics::new();
    if let Some(first) = all.first() {
        for k in first.keys() {
            let v: Vec<f64> = all.iter().filter_map(|m| m.get(k).copied()).collect();
            med.insert(k.clone(), median(&v));
        }
    }
    Ok(med)
}

/// `k=v k=v ...` with one decimal (integers as integers).
pub fn kv_line(m: &Metrics) -> String {
    m.iter()
        .map(|(k, v)| {
            if v.fract() == 0.0 && v.abs() < 1e15 {
                format!("{k}={v:.0}")
            } else {
                format!("{k}={v:.2}")
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

fn run_once(o: &SuiteOpts) -> Result<Metrics> {
    let mut m = run_config(o, None)?;
    if let Some(p) = o.rt_priority {
        let rt = run_config(o, Some(p)).context("under SCHED_FIFO")?;
        m.extend(rt.into_iter().map(|(k, v)| (format!("rt_{k}"), v)));
    }
    Ok(m)
}

/// The ping/pong passes, by `--handler`, and their keys' prefixes: the task pair, as
/// every ratbot node reads its topics (unprefixed, comparable with every earlier run);
/// both ends on rustdds's event-loop thread, as ddsperf's listeners; the task's loop as
/// inline tasks, polled where they are woken.
const HANDLERS: [(&str, &str); 3] = [
    ("task", ""),
    ("listener", "listener_"),
    ("inline", "inline_"),
];

/// Every part once, all processes at normal priority (`rt: None`) or SCHED_FIFO `rt`.
fn run_config(o: &SuiteOpts, rt: Option<u8>) -> Result<Metrics> {
    let mut m = Metrics::new();
    m.insert("load1_start".into(), load1());
    let mut rss: Vec<f64> = Vec::new();

    // 1. ddsperf, same size and rate, same namespace, before our passes (and after them).
    let mut baseline_runs = Vec::new();
    baseline_runs.extend(ddsperf_pass(o, rt)?);

    // 2. Round trip through the node runtime, once per way of handling the samples.
    let launch = Launch {
        bin_dir: &o.bin_dir,
        domain: o.domain,
        rt,
    };
    let mut pong_cpus = Vec::new();
    for (handler, prefix) in HANDLERS {
        let (pass, pong_cpu) = run_pingpong(o, &launch, handler, &mut rss)?;
        m.extend(pass.into_iter().map(|(k, v)| (format!("{prefix}{k}"), v)));
        pong_cpus.push((prefix, pong_cpu));
    }

    baseline_runs.extend(ddsperf_pass(o, rt)?);
    let baseline = ddsperf::Baseline::of(&baseline_runs);
    match &baseline {
        Some(b) => {
            m.insert("ddsperf_rtt_p50_us".into(), b.rtt.p50_us);
            m.insert("ddsperf_rtt_p90_us".into(), b.rtt.p90_us);
            m.insert("ddsperf_rtt_p99_us".into(), b.rtt.p99_us);
            m.insert("ddsperf_rtt_max_us".into(), b.rtt.max_us);
            if let Some(d) = b.cpu_drift {
                m.insert("ddsperf_cpu_drift".into(), d);
            }
            for (_, prefix) in HANDLERS {
                if let Some(p50) = m.get(&format!("{prefix}rtt_p50_us")).copied() {
                    m.insert(format!("{prefix}rtt_p50_ratio"), p50 / b.rtt.p50_us);
                }
                if let Some(p99) = m.get(&format!("{prefix}rtt_p99_us")).copied() {
                    m.insert(format!("{prefix}rtt_p99_ratio"), p99 / b.rtt.p99_us);
                }
            }
        }
        None if o.ddsperf => eprintln!(
            "ratbot-bench: ddsperf not installed (apt-get install cyclonedds-tools); skipping it"
        ),
        None => {}
    }
    let ddsperf_cpu = baseline.as_ref().and_then(|b| b.cpu_us_per_msg);
    for (prefix, pong_cpu) in &pong_cpus {
        cpu::insert(&mut m, prefix, pong_cpu, ddsperf_cpu);
    }

    // 3. The chain at each rate.
    for &hz in &o.rates {
        let c = run_chain(o, hz, rt)?;
        rss.extend(c.rss.iter().copied());
        for (k, v) in c.metrics {
            m.insert(k, v);
        }
    }
    m.insert("max_rss_mb".into(), rss.iter().copied().fold(0.0, f64::max));
    m.insert("load1_end".into(), load1());
    Ok(m)
}

/// One `ddsperf` ping/pong run like ours, if ddsperf is wanted and installed.
fn ddsperf_pass(o: &SuiteOpts, rt: Option<u8>) -> Result<Option<(Summary, cpu::Window)>> {
    if !o.ddsperf {
        return Ok(None);
    }
    ddsperf::run(o.domain, 500.0, IMU_BYTES, o.duration + o.warmup, rt)
}

/// One ping/pong run, both with `--handler` as given: the ping's keys and the pong's CPU
/// over the ping's window. The pong's and the ping's RSS go to `rss`.
fn run_pingpong(
    o: &SuiteOpts,
    launch: &Launch,
    handler: &str,
    rss: &mut Vec<f64>,
) -> Result<(Metrics, cpu::Window)> {
    let qos = match o.qos {
        QosKind::BestEffort => "best-effort",
        QosKind::Reliable => "reliable",
    };
    let mut m = Metrics::new();
    let mut pong = launch.start(
        "ratbot-bench",
        &["pong", "--qos", qos, "--handler", handler],
    )?;
    let mut ping = launch.start_piped(
        "ratbot-bench",
        &[
            "ping",
            "--qos",
            qos,
            "--handler",
            handler,
            "--rate",
            "500",
            "--warmup",
            &secs(o.warmup),
            "--duration",
            &secs(o.duration),
        ],
    )?;
    let ping_pid = ping.pid();
    let (out, pong_cpu) = cpu::follow_ping(&mut ping, pong.pid())?;
    check_policy("pong", pong.pid(), launch.rt)?;
    rss.extend(procstat::peak_rss_mb(pong.pid()).ok());
    pong.stop();
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().rev().find(|l| l.contains("rtt_p50_us="));
    let Some(line) = line else {
        bail!(
            "ping (pid {ping_pid}, pong --handler {handler}) printed no result: {}",
            pong_hint(&out)
        );
    };
    let ping_kv = parse_kv(line);
    for k in [
        "rtt_p50_us",
        "rtt_p90_us",
        "rtt_p99_us",
        "rtt_max_us",
        "rtt_n",
        "lost",
    ] {
        if let Some(v) = ping_kv.get(k) {
            m.insert(k.to_string(), *v);
        }
    }
    if let Some(v) = ping_kv.get("rss_mb") {
        rss.push(*v);
    }
    Ok((m, pong_cpu))
}

struct ChainRun {
    metrics: Metrics,
    rss: Vec<f64>,
}

fn run_chain(o: &SuiteOpts, hz: f64, rt: Option<u8>) -> Result<ChainRun> {
    let tag = format!("{}hz", hz.round());
    let log = std::env::temp_dir().join(format!(
        "ratbot-bench-ticks-{}-{tag}.txt",
        std::process::id()
    ));
    let rate = format!("{hz}");
    let freq = format!("{}", o.stride_frequency);
    let log_s = log.to_string_lossy().into_owned();
    let started = Instant::now();
    let launch = Launch {
        bin_dir: &o.bin_dir,
        domain: o.domain,
        rt,
    };
    let mut spine = launch.start("ratbot-spine", &[])?;
    let mut gait = launch.start(
        "ratbot-gait",
        &[
            "--rate",
            &rate,
            "--stride-frequency",
            &freq,
            "--timing-log",
            &log_s,
        ],
    )?;
    let mut consumer = launch.start_piped(
        "ratbot-bench",
        &[
            "chain",
            "--rate",
            &rate,
            "--warmup",
            &secs(o.warmup),
            "--max-duration",
            "600",
        ],
    )?;
    // Discovery and matching take about a second; then the warm-up the consumer skips.
    let settle = Duration::from_millis(1500) + o.warmup;
    std::thread::sleep(settle);
    let pids = [
        ("gait", gait.pid()),
        ("spine", spine.pid()),
        ("consumer", consumer.pid()),
    ];
    for (name, pid) in pids {
        check_policy(name, pid, rt)?;
    }
    let a: Vec<_> = pids
        .iter()
        .map(|(_, p)| procstat::cpu(*p))
        .collect::<Result<_>>()?;
    std::thread::sleep(o.duration);
    let b: Vec<_> = pids
        .iter()
        .map(|(_, p)| procstat::cpu(*p))
        .collect::<Result<_>>()?;
    let mut metrics = Metrics::new();
    let mut rss = Vec::new();
    for (i, (name, pid)) in pids.iter().enumerate() {
        metrics.insert(
            format!("cpu_pct_{name}_{tag}"),
            procstat::share_pct(a[i], b[i]),
        );
        let r = procstat::peak_rss_mb(*pid)?;
        metrics.insert(format!("rss_mb_{name}_{tag}"), r);
        rss.push(r);
    }
    // Before stopping anything: the time the stops take (seconds under load) is not loop
    // time, and counting it skipped every tick of a 1 s run (gait_ticks = 0 in a CI run).
    let ran = started.elapsed();
    // SIGINT ends the consumer's run; it prints its numbers on the way out.
    consumer.signal(libc::SIGINT);
    let out = consumer.wait_output().context("wait for chain consumer")?;
    gait.stop();
    spine.stop();
    let text = String::from_utf8_lossy(&out.stdout);
    let Some(line) = text.lines().rev().find(|l| l.contains("chain_p50_us=")) else {
        bail!("chain consumer printed no result at {tag}");
    };
    for (k, v) in parse_kv(line) {
        metrics.insert(format!("{k}_{tag}"), v);
    }
    // Loop timing: skip the ticks before the measurement window.
    let skip_ticks = (ran.saturating_sub(o.duration).as_secs_f64() * hz) as u64;
    let ticks = std::fs::read_to_string(&log).with_context(|| format!("read {}", log.display()))?;
    let _ = std::fs::remove_file(&log);
    let (jitter, late) = loop_timing(&ticks, skip_ticks);
    metrics.insert(format!("gait_jitter_p50_us_{tag}"), jitter.p50_us);
    metrics.insert(format!("gait_jitter_p99_us_{tag}"), jitter.p99_us);
    metrics.insert(format!("gait_jitter_max_us_{tag}"), jitter.max_us);
    metrics.insert(format!("gait_late_p99_us_{tag}"), late.p99_us);
    metrics.insert(format!("gait_ticks_{tag}"), jitter.count as f64);
    Ok(ChainRun { metrics, rss })
}

/// Period jitter `|t_i - t_{i-1} - period|` of consecutive ticks, and wake-up lateness,
/// from a `TickLog` (`<index> <late_ns>` lines), ignoring ticks with index <= `skip`.
pub fn loop_timing(text: &str, skip: u64) -> (Summary, Summary) {
    let (mut jitter, mut late) = ratbot_node::rate::tick_log_timing(text, skip);
    (Summary::of_us(&mut jitter), Summary::of_us(&mut late))
}

/// `key=value` pairs of a line (non-numeric values dropped).
pub fn parse_kv(line: &str) -> BTreeMap<String, f64> {
    line.split_whitespace()
        .filter_map(|w| {
            let (k, v) = w.split_once('=')?;
            Some((k.to_string(), v.parse().ok()?))
        })
        .collect()
}

/// A real-time run whose nodes could not switch to SCHED_FIFO would report normal numbers
/// under the `rt_` keys; refuse instead.
fn check_policy(name: &str, pid: u32, rt: Option<u8>) -> Result<()> {
    let Some(want) = rt else {
        return Ok(());
    };
    let tid = libc::pid_t::try_from(pid).context("pid")?;
    let (policy, prio) = ratbot_node::realtime::policy_of(tid)
        .with_context(|| format!("scheduling policy of {name} (pid {pid})"))?;
    anyhow::ensure!(
        policy == libc::SCHED_FIFO && prio == i32::from(want),
        "{name} (pid {pid}) is not running under SCHED_FIFO {want} (policy {policy}, priority \
         {prio}): no permission? (its log says why)"
    );
    Ok(())
}

fn secs(d: Duration) -> String {
    format!("{}", d.as_secs_f64())
}

fn load1() -> f64 {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse().ok())
        .unwrap_or(f64::NAN)
}

fn pong_hint(out: &std::process::Output) -> String {
    let err = String::from_utf8_lossy(&out.stderr);
    let tail: Vec<&str> = err.lines().rev().take(5).collect();
    tail.into_iter().rev().collect::<Vec<_>>().join("\n")
}

/// How a configuration's processes are started: where the binaries are, the domain, and
/// the real-time priority (`None`: normal scheduling). The processes are the test kit's
/// [`NodeProcess`]es: SIGINT, then SIGKILL after 5 s, on `stop` or drop.
struct Launch<'a> {
    bin_dir: &'a Path,
    domain: u16,
    rt: Option<u8>,
}

impl Launch<'_> {
    fn command(&self, bin: &str, args: &[&str]) -> Result<NodeCommand> {
        let path = self.bin_dir.join(bin);
        anyhow::ensure!(
            path.exists(),
            "{} is not built (launch-scripts/bench-latency.sh builds it)",
            path.display()
        );
        Ok(NodeProcess::command_in(self.bin_dir, bin, self.domain)
            .args(args)
            .env(
                ratbot_node::names::ENV_RT_PRIORITY,
                self.rt.map_or_else(|| "0".to_string(), |p| p.to_string()),
            )
            // Overrun warnings and rustdds chatter would swamp the output; errors still show.
            .env(
                "RUST_LOG",
                std::env::var("RATBOT_BENCH_LOG").unwrap_or_else(|_| "error".into()),
            ))
    }
    fn start(&self, bin: &str, args: &[&str]) -> Result<NodeProcess> {
        self.command(bin, args)?
            .stdout(Sink::Null)
            .stderr(Sink::Inherit)
            .try_spawn()
            .with_context(|| format!("start {bin}"))
    }
    /// Started with its stdout and stderr piped, for [`NodeProcess::wait_output`].
    fn start_piped(&self, bin: &str, args: &[&str]) -> Result<NodeProcess> {
        self.command(bin, args)?
            .stdout(Sink::Piped)
            .stderr(Sink::Piped)
            .try_spawn()
            .with_context(|| format!("start {bin}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kv_round_trip() {
        let kv = parse_kv("rtt_p50_us=188.2 rtt_n=3967 junk x=abc");
        assert_eq!(kv.get("rtt_p50_us"), Some(&188.2));
        assert_eq!(kv.get("rtt_n"), Some(&3967.0));
        assert!(!kv.contains_key("x"));
        let mut m = Metrics::new();
        m.insert("a".into(), 2.0);
        m.insert("b".into(), 1.25);
        assert_eq!(kv_line(&m), "a=2 b=1.25");
    }

    #[test]
    fn jitter_from_tick_log() {
        // Lateness 10, 30, 20 us on ticks 1..3, then a skipped tick (5).
        let log = "1 10000\n2 30000\n3 20000\n5 20000\nbad line\n";
        let (j, l) = loop_timing(log, 0);
        assert_eq!(j.count, 2); // 1->2 and 2->3; 3->5 is not consecutive
        assert_eq!(j.max_us, 20.0);
        assert_eq!(l.count, 4);
        assert_eq!(l.max_us, 30.0);
        // Only 2->3 is left: tick 3's period still uses tick 2's (skipped) wake time.
        let (j, l) = loop_timing(log, 2);
        assert_eq!((j.count, l.count), (1, 2));
    }
}
