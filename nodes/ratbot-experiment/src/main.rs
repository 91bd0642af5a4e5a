//! ratbot-experiment: the paper's comparison of the three spine controllers, run in
//! process through the same step functions as the nodes (no DDS, deterministic).
//!
//! `cargo run --release -p ratbot-experiment -- --out results/`
//! `cargo run --release -p ratbot-experiment -- --bench 5` (wall time of the full sweep)

mod figures;
mod output;
mod sweep;
mod traces;
#[cfg(feature = "mujoco")]
mod twin;

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::{Parser, ValueEnum};
use ratbot_core::RobotDescription;
use ratbot_core::spine::ControllerKind;
use ratbot_sim::{SimModel, SimParams};

use crate::sweep::{SweepConfig, cells, paper_frequencies, run_sweep};

/// Which body the sweep runs in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Sim {
    /// The reduced model (ratbot-sim): tipping about the stance diagonal, fast.
    Reduced,
    /// The MuJoCo twin (ratbot-twin): contacts, slip, speed from the trunk.
    Mujoco,
}

#[derive(Parser, Debug)]
#[command(
    about = "Sweep stride frequency x controller x repeat in the simulator; write runs.csv, summary.md and figures"
)]
struct Cli {
    /// Output directory (created if missing).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Base seed; each run's seed is derived from it, the controller, the frequency index and the repeat.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Repeats per (controller, frequency).
    #[arg(long, default_value_t = 10)]
    repeats: u32,
    /// Stride frequencies in Hz, comma-separated [default: the paper's 0.5 + 0.4 m, m = 0..10].
    #[arg(long, value_delimiter = ',')]
    frequencies: Option<Vec<f64>>,
    /// Simulated seconds per run.
    #[arg(long, default_value_t = 10.0)]
    duration: f64,
    /// Time step (s): the rate the gait, spine and simulation are stepped at (the mock's default 500 Hz).
    #[arg(long, default_value_t = 0.002)]
    dt: f64,
    /// Half strides left out at the start of each run (transient of the random initial state).
    #[arg(long, default_value_t = 2)]
    settle: usize,
    /// Robot description TOML [default: ratbot-core's rat_robot.toml].
    #[arg(long)]
    robot: Option<PathBuf>,
    /// Simulation parameters TOML [default: ratbot-sim's sim.toml].
    #[arg(long)]
    sim_params: Option<PathBuf>,
    /// Benchmark: run the full sweep N times without writing anything, print each wall time and the median.
    #[arg(long, value_name = "N")]
    bench: Option<usize>,
    /// The body: the reduced model or the MuJoCo twin (built with `--features mujoco`).
    #[arg(long, value_enum, default_value = "reduced")]
    sim: Sim,
    /// Hide the progress bar.
    #[arg(long)]
    quiet: bool,
    /// The controllers: the paper's three, or those and adaptive-balance-spine.
    #[arg(long, value_enum, default_value = "paper")]
    controllers: Controllers,
    /// The controllers believe a CoM off by DX,DY m (paper frame, +y right) from the
    /// robot file's; the simulated body keeps the file's.
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "DX,DY",
        allow_hyphen_values = true
    )]
    com_error: Option<Vec<f64>>,
    /// adaptive-balance-spine's parts: lag compensation and CoM estimation, or one alone.
    #[arg(long, value_enum, default_value = "both")]
    adaptive_parts: AdaptiveParts,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum AdaptiveParts {
    Both,
    Lag,
    Com,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Controllers {
    /// non-spine, spine, balance-spine.
    Paper,
    /// The paper's three and adaptive-balance-spine.
    All,
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    let robot = RobotDescription::load(cli.robot.as_deref())?;
    let params = match &cli.sim_params {
        Some(p) => SimParams::from_file(p)?,
        None => SimParams::default(),
    };
    let frequencies = cli.frequencies.clone().unwrap_or_else(paper_frequencies);
    if frequencies.is_empty() || frequencies.iter().any(|f| !(f.is_finite() && *f > 0.0)) {
        bail!("--frequencies must be positive numbers, got {frequencies:?}");
    }
    if !(cli.duration.is_finite() && cli.duration > 0.0 && cli.dt.is_finite() && cli.dt > 0.0) {
        bail!("--duration and --dt must be positive");
    }
    if cli.repeats == 0 {
        bail!("--repeats must be at least 1");
    }
    let cfg = SweepConfig {
        seed: cli.seed,
        repeats: cli.repeats,
        frequencies,
        duration: cli.duration,
        dt: cli.dt,
        settle_half_strides: cli.settle,
        controllers: match cli.controllers {
            Controllers::Paper => ControllerKind::PAPER.to_vec(),
            Controllers::All => ControllerKind::ALL.to_vec(),
        },
        adaptive: ratbot_core::adaptive::AdaptiveConfig {
            lag_compensation: cli.adaptive_parts != AdaptiveParts::Com,
            com_estimation: cli.adaptive_parts != AdaptiveParts::Lag,
            ..Default::default()
        },
    };
    // The controllers' robot: the file's, or one with a wrong CoM.
    let believed = match cli.com_error.as_deref() {
        None => robot.clone(),
        Some(&[dx, dy]) if dx.is_finite() && dy.is_finite() => {
            let mut b = robot.clone();
            b.body.cx += dx;
            b.body.cy += dy;
            b.validate()
                .map_err(|e| anyhow::anyhow!("--com-error {dx},{dy}: {e}"))?;
            b
        }
        Some(v) => bail!("--com-error takes DX,DY in m, got {v:?}"),
    };
    if cli.sim == Sim::Mujoco {
        if cli.com_error.is_some() {
            bail!(
                "--com-error runs in the reduced model only: the twin's body is generated from the same robot file the controllers read"
            );
        }
        return mujoco(&cli, &robot, &params, &cfg);
    }
    let model = SimModel::new(&robot, params);
    let robot = believed;

    if let Some(n) = cli.bench {
        return bench(&robot, &model, &cfg, n.max(1));
    }
    let Some(out) = &cli.out else {
        bail!("--out DIR is required (or --bench N)");
    };
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;

    let t0 = Instant::now();
    let rows = run_sweep(&robot, &model, &cfg, !cli.quiet)?;
    let sweep_time = t0.elapsed();
    output::write_csv(&out.join("runs.csv"), &rows)?;
    let cells = cells(&cfg, &rows);
    let summary = output::summary_markdown(&cfg, &cells);
    std::fs::write(out.join("summary.md"), &summary).context("writing summary.md")?;

    figures::register_font()?;
    let dis = traces::dis_trace(&robot, &model, cfg.seed, cfg.dt)?;
    let flexion = traces::flexion_trace(&robot, &model, cfg.seed, cfg.dt)?;
    let foot = traces::foot_trace(&robot, &model, cfg.seed, cfg.dt)?;
    let names = figures::write_all(
        out,
        &figures::FigureData {
            cells: &cells,
            dis: &dis,
            flexion: &flexion,
            foot: &foot,
        },
    )?;
    println!("{summary}");
    eprintln!(
        "{} runs in {:.2} s wall; wrote runs.csv, summary.md, {} (png, svg) to {}",
        rows.len(),
        sweep_time.as_secs_f64(),
        names.join(", "),
        out.display()
    );
    Ok(())
}

#[cfg(feature = "mujoco")]
fn mujoco(
    cli: &Cli,
    robot: &RobotDescription,
    params: &SimParams,
    cfg: &SweepConfig,
) -> anyhow::Result<()> {
    // Refuse a robot file the twin cannot build before anything runs.
    ratbot_twin::TwinConfig::from_robot(robot)?;
    if let Some(n) = cli.bench {
        return bench_with(cfg, n.max(1), || {
            Ok(twin::run_sweep(robot, params, cfg, false)?.len())
        });
    }
    let Some(out) = &cli.out else {
        bail!("--out DIR is required (or --bench N)");
    };
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let name = cli
        .robot
        .as_deref()
        .and_then(|p| p.file_stem())
        .map_or("rat_robot".to_string(), |s| {
            s.to_string_lossy().into_owned()
        });
    twin::write_all(robot, &name, params, cfg, out, !cli.quiet)
}

#[cfg(not(feature = "mujoco"))]
fn mujoco(
    _cli: &Cli,
    _robot: &RobotDescription,
    _params: &SimParams,
    _cfg: &SweepConfig,
) -> anyhow::Result<()> {
    Err(ratbot_twin::TwinError::NotBuilt.into())
}

fn bench(
    robot: &RobotDescription,
    model: &SimModel,
    cfg: &SweepConfig,
    n: usize,
) -> anyhow::Result<()> {
    bench_with(cfg, n, || Ok(run_sweep(robot, model, cfg, false)?.len()))
}

fn bench_with(
    cfg: &SweepConfig,
    n: usize,
    sweep: impl Fn() -> anyhow::Result<usize>,
) -> anyhow::Result<()> {
    let mut times = Vec::with_capacity(n);
    let mut runs = 0;
    for i in 0..n {
        let t0 = Instant::now();
        runs = sweep()?;
        let t = t0.elapsed().as_secs_f64();
        eprintln!("sweep {}/{n}: {runs} runs in {t:.3} s", i + 1);
        times.push(t);
    }
    times.sort_by(f64::total_cmp);
    let median = if n % 2 == 1 {
        times[n / 2]
    } else {
        (times[n / 2 - 1] + times[n / 2]) / 2.0
    };
    println!(
        "full sweep: {runs} runs x {} s simulated, {} threads: median {median:.3} s wall over {n} sweeps (min {:.3}, max {:.3})",
        cfg.duration,
        rayon::current_num_threads(),
        times[0],
        times[n - 1]
    );
    Ok(())
}
