//! `ratbot-bench`: latency, RSS and CPU benchmarks of the node runtime (see README.md).
//!
//! `run` is the whole suite (what `launch-scripts/bench-latency.sh` calls); the other
//! subcommands are the processes it starts, usable by hand for experiments.

mod chain;
mod cpu;
mod ddsperf;
mod pingpong;
mod procstat;
mod stats;
mod suite;

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use ratbot_node::{NodeArgs, init_logging};

use pingpong::QosKind;

#[derive(Parser)]
#[command(
    version,
    about = "Latency/RSS/CPU benchmarks of the ratbot node runtime"
)]
struct Cli {
    #[command(flatten)]
    node: NodeArgs,
    /// tokio runtime flavour of this process (ping/pong/chain).
    #[arg(long, value_enum, default_value_t = Flavor::CurrentThread, global = true)]
    runtime: Flavor,
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Flavor {
    CurrentThread,
    MultiThread,
}

#[derive(Subcommand)]
enum Cmd {
    /// The whole suite, repeated; the last line is the medians as key=value pairs.
    Run {
        #[arg(long, default_value_t = 5)]
        repeats: usize,
        /// Seconds measured per part.
        #[arg(long, default_value_t = 10.0)]
        duration: f64,
        /// Seconds not counted at the start of each part.
        #[arg(long, default_value_t = 1.0)]
        warmup: f64,
        /// One short repeat (smoke test): --repeats 1 --duration 1 --warmup 0.5.
        #[arg(long)]
        quick: bool,
        /// Where ratbot-gait, ratbot-spine and this binary are (default: next to this binary).
        #[arg(long)]
        bin_dir: Option<PathBuf>,
        /// DDS domain of the runs (default: ROS_DOMAIN_ID, else 37).
        // 37: `BENCH_DEFAULT` of ratbot_node::testing::domains.
        #[arg(long)]
        domain: Option<u16>,
        #[arg(long, value_enum, default_value_t = QosKind::BestEffort)]
        qos: QosKind,
        /// Chain rates, Hz.
        #[arg(long, value_delimiter = ',', default_value = "200,500")]
        rates: Vec<f64>,
        /// Skip the ddsperf reference.
        #[arg(long)]
        no_ddsperf: bool,
        /// Gait stride frequency during the chain runs, Hz.
        #[arg(long, default_value_t = 1.3)]
        stride_frequency: f64,
        /// Also run every part with all processes (ddsperf included, through `chrt`)
        /// under SCHED_FIFO at this priority; those keys get an `rt_` prefix. 0: don't.
        #[arg(long, default_value_t = 0)]
        rt_priority: u8,
    },
    /// Echo /bench/ping back on /bench/pong until SIGINT/SIGTERM.
    Pong {
        #[arg(long, value_enum, default_value_t = QosKind::BestEffort)]
        qos: QosKind,
        /// Where each ping is handled.
        #[arg(long, value_enum, default_value_t = pingpong::Handler::Task)]
        handler: pingpong::Handler,
    },
    /// Ping at a fixed rate and print the round-trip percentiles.
    Ping {
        #[arg(long, value_enum, default_value_t = QosKind::BestEffort)]
        qos: QosKind,
        /// Where each echo is timed.
        #[arg(long, value_enum, default_value_t = pingpong::Handler::Task)]
        handler: pingpong::Handler,
        #[arg(long, default_value_t = 500.0)]
        rate: f64,
        /// Seconds after the first echo that are not counted.
        #[arg(long, default_value_t = 1.0)]
        warmup: f64,
        /// Seconds measured.
        #[arg(long, default_value_t = 10.0)]
        duration: f64,
    },
    /// Time a bare rate loop (no DDS): the tokio timer against the timerfd `Rate`.
    Rate {
        #[arg(long, default_value_t = 200.0)]
        hz: f64,
        #[arg(long, default_value_t = 5.0)]
        seconds: f64,
        /// `tokio` (1 ms wheel) or `timerfd` (what `Rate::new` uses).
        #[arg(long, default_value = "timerfd")]
        timer: String,
    },
    /// Consume /gait/state and /joint_commands until SIGINT; print the chain latency.
    Chain {
        /// The gait's loop rate, Hz (to tell quarter-stride extra states from ticks).
        #[arg(long, default_value_t = 200.0)]
        rate: f64,
        #[arg(long, default_value_t = 1.0)]
        warmup: f64,
        /// Stop by itself after this many seconds.
        #[arg(long, default_value_t = 600.0)]
        max_duration: f64,
    },
}

fn main() -> Result<()> {
    init_logging()?;
    let cli = Cli::parse();
    if let Cmd::Run { .. } = cli.cmd {
        // The suite only starts processes; it needs no runtime of its own.
        return run_suite(cli.cmd);
    }
    // As `ratbot_node::run` does, so the chain consumer's RSS compares with the nodes'.
    ratbot_node::malloc::one_arena();
    let rt = match cli.runtime {
        Flavor::CurrentThread => tokio::runtime::Builder::new_current_thread(),
        Flavor::MultiThread => tokio::runtime::Builder::new_multi_thread(),
    }
    .enable_all()
    .build()?;
    ratbot_node::entry::run_on(&rt, run_node(cli))
}

fn run_suite(cmd: Cmd) -> Result<()> {
    let Cmd::Run {
        mut repeats,
        mut duration,
        mut warmup,
        quick,
        bin_dir,
        domain,
        qos,
        rates,
        no_ddsperf,
        stride_frequency,
        rt_priority,
    } = cmd
    else {
        unreachable!("run_suite is only called for Cmd::Run");
    };
    if quick {
        (repeats, duration, warmup) = (1, 1.0, 0.5);
    }
    anyhow::ensure!(repeats >= 1, "--repeats must be at least 1");
    anyhow::ensure!(
        rates
            .iter()
            .all(|r| r.is_finite() && *r > 0.0 && *r <= 2000.0),
        "--rates must be in (0, 2000] Hz"
    );
    let bin_dir = match bin_dir {
        Some(d) => d,
        None => std::env::current_exe()?
            .parent()
            .context("no directory above this binary")?
            .to_path_buf(),
    };
    let domain = match domain {
        Some(d) => d,
        None => match std::env::var("ROS_DOMAIN_ID") {
            Ok(s) if !s.trim().is_empty() => ratbot_node::context::parse_domain_id(&s)?,
            _ => ratbot_node::testing::domains::BENCH_DEFAULT,
        },
    };
    let opts = suite::SuiteOpts {
        repeats,
        duration: secs(duration)?,
        warmup: secs(warmup)?,
        domain,
        bin_dir,
        qos,
        rates,
        ddsperf: !no_ddsperf,
        stride_frequency,
        rt_priority: match rt_priority {
            0 => None,
            p => Some(
                ratbot_node::realtime::parse_priority(&p.to_string())?.context("--rt-priority")?,
            ),
        },
    };
    let med = suite::run(&opts)?;
    println!(
        "bench repeats={repeats} duration_s={duration} {}",
        suite::kv_line(&med)
    );
    Ok(())
}

async fn run_node(cli: Cli) -> Result<()> {
    match cli.cmd {
        Cmd::Run { .. } => unreachable!("handled in main"),
        Cmd::Pong { qos, handler } => pingpong::pong(&cli.node, qos, handler).await,
        Cmd::Ping {
            qos,
            handler,
            rate,
            warmup,
            duration,
        } => {
            let r = pingpong::ping(
                &cli.node,
                qos,
                handler,
                rate,
                secs(warmup)?,
                secs(duration)?,
            )
            .await?;
            let rss = procstat::peak_rss_mb(std::process::id()).unwrap_or(f64::NAN);
            println!(
                "{} sent={} lost={} rss_mb={rss:.1}",
                r.rtt.kv("rtt"),
                r.sent,
                r.lost
            );
            Ok(())
        }
        Cmd::Rate { hz, seconds, timer } => {
            anyhow::ensure!(hz.is_finite() && hz > 0.0, "--hz must be > 0");
            let mut r = match timer.as_str() {
                "tokio" => ratbot_node::Rate::tokio_timer(hz),
                "timerfd" => ratbot_node::Rate::new(hz),
                other => anyhow::bail!("--timer is tokio or timerfd, not {other:?}"),
            };
            let n = (seconds * hz).ceil() as u64;
            let mut text = String::new();
            for _ in 0..n {
                let t = r.tick().await;
                text.push_str(&format!("{} {}\n", t.index, t.late.as_nanos()));
            }
            let (jitter, late) = suite::loop_timing(&text, 0);
            println!(
                "timer={timer} hz={hz} {} {}",
                jitter.kv("jitter"),
                late.kv("late")
            );
            Ok(())
        }
        Cmd::Chain {
            rate,
            warmup,
            max_duration,
        } => {
            anyhow::ensure!(rate.is_finite() && rate > 0.0, "--rate must be > 0 Hz");
            let period = Duration::from_secs_f64(1.0 / rate);
            let r = chain::consume(&cli.node, period, secs(warmup)?, secs(max_duration)?).await?;
            println!(
                "{} {} unmatched={}",
                r.tick.kv("chain"),
                r.extra.kv("chain_extra"),
                r.unmatched
            );
            Ok(())
        }
    }
}

fn secs(s: f64) -> Result<Duration> {
    anyhow::ensure!(s.is_finite() && s >= 0.0, "durations are seconds >= 0");
    Ok(Duration::from_secs_f64(s))
}
