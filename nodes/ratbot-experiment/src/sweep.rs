//! The sweep: every (controller, frequency, repeat) run, in parallel, in a fixed order.

use indicatif::{ParallelProgressIterator, ProgressBar, ProgressStyle};
use ratbot_core::RobotDescription;
use ratbot_core::adaptive::AdaptiveConfig;
use ratbot_core::spine::ControllerKind;
use ratbot_sim::SimModel;
use ratbot_sim::closed_loop::{RunResult, RunSpec, calibrate, run_from, run_seed};
use rayon::prelude::*;

/// The paper's stride frequencies: `0.5 + 0.4 m` Hz, `m = 0..10`.
pub fn paper_frequencies() -> Vec<f64> {
    (0..=10).map(|m| 0.5 + 0.4 * m as f64).collect()
}

#[derive(Debug, Clone)]
pub struct SweepConfig {
    pub seed: u64,
    pub repeats: u32,
    pub frequencies: Vec<f64>,
    pub duration: f64,
    pub dt: f64,
    pub settle_half_strides: usize,
    /// The controllers swept (the paper's three, or those and adaptive-balance-spine).
    pub controllers: Vec<ControllerKind>,
    /// adaptive-balance-spine's settings (which parts are on).
    pub adaptive: AdaptiveConfig,
}

/// The slow trot each adaptive-balance-spine run starts from (the CoM estimate is made
/// only up to 1.5 Hz): 15 s at 1.0 Hz, with the run's own seed.
pub const CALIBRATION_FREQUENCY: f64 = 1.0;
pub const CALIBRATION_SECONDS: f64 = 15.0;

#[derive(Debug, Clone, Copy)]
pub struct RunRow {
    pub controller: ControllerKind,
    pub frequency_index: u32,
    pub repeat: u32,
    pub spec: RunSpec,
    pub result: RunResult,
}

pub fn specs(cfg: &SweepConfig) -> Vec<(ControllerKind, u32, u32, RunSpec)> {
    let mut out = Vec::new();
    for &controller in &cfg.controllers {
        for (m, &f) in cfg.frequencies.iter().enumerate() {
            for repeat in 0..cfg.repeats {
                let m = m as u32;
                out.push((
                    controller,
                    m,
                    repeat,
                    RunSpec {
                        controller,
                        stride_frequency: f,
                        seed: run_seed(cfg.seed, controller, m, repeat),
                        duration: cfg.duration,
                        dt: cfg.dt,
                        settle_half_strides: cfg.settle_half_strides,
                    },
                ));
            }
        }
    }
    out
}

/// Runs the sweep. The runs are independent and seeded by position, and rayon's
/// `collect` keeps the input order, so the rows do not depend on thread scheduling.
/// `robot` is what the controllers believe; `model` the simulated body (its own CoM).
pub fn run_sweep(
    robot: &RobotDescription,
    model: &SimModel,
    cfg: &SweepConfig,
    progress: bool,
) -> anyhow::Result<Vec<RunRow>> {
    let specs = specs(cfg);
    let bar = if progress {
        ProgressBar::new(specs.len() as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} runs, eta {eta}")
            .map_err(|e| anyhow::anyhow!("progress bar template: {e}"))?
            .progress_chars("=> "),
    );
    let rows = specs
        .par_iter()
        .progress_with(bar.clone())
        .map(|&(controller, frequency_index, repeat, spec)| {
            let start = if controller == ControllerKind::AdaptiveBalanceSpine {
                let c = calibrate(
                    robot,
                    model,
                    cfg.adaptive,
                    spec.seed,
                    CALIBRATION_FREQUENCY,
                    CALIBRATION_SECONDS,
                    spec.dt,
                )?;
                Some(c.adaptive)
            } else {
                None
            };
            let result = run_from(robot, model, &spec, start, |_| {})?;
            Ok(RunRow {
                controller,
                frequency_index,
                repeat,
                spec,
                result,
            })
        })
        .collect::<Result<Vec<_>, ratbot_sim::closed_loop::ClosedLoopError>>()?;
    bar.finish_and_clear();
    Ok(rows)
}

/// Aggregate of the repeats of one (controller, frequency).
#[derive(Debug, Clone, Copy)]
pub struct Cell {
    pub controller: ControllerKind,
    pub frequency: f64,
    pub roll: Stat,
    pub pitch: Stat,
    pub signed_pitch: Stat,
    pub dis: Stat,
    pub speed: Stat,
    pub saturations: usize,
    pub rate_limited_steps: usize,
}

#[derive(Debug, Clone, Copy)]
pub struct Stat {
    pub mean: f64,
    pub min: f64,
    pub max: f64,
}

impl Stat {
    pub fn of(v: impl Iterator<Item = f64> + Clone) -> Self {
        let n = v.clone().count().max(1) as f64;
        Stat {
            mean: v.clone().sum::<f64>() / n,
            min: v.clone().fold(f64::INFINITY, f64::min),
            max: v.fold(f64::NEG_INFINITY, f64::max),
        }
    }
}

pub fn cells(cfg: &SweepConfig, rows: &[RunRow]) -> Vec<Cell> {
    let mut out = Vec::new();
    for &controller in &cfg.controllers {
        for (m, &frequency) in cfg.frequencies.iter().enumerate() {
            let rs: Vec<&RunRow> = rows
                .iter()
                .filter(|r| r.controller == controller && r.frequency_index as usize == m)
                .collect();
            let it = |f: fn(&RunRow) -> f64| rs.iter().map(move |r| f(r));
            out.push(Cell {
                controller,
                frequency,
                roll: Stat::of(it(|r| r.result.summary.mean_roll)),
                pitch: Stat::of(it(|r| r.result.summary.mean_pitch)),
                signed_pitch: Stat::of(it(|r| r.result.summary.signed_pitch)),
                dis: Stat::of(it(|r| r.result.summary.mean_abs_dis_mid_stance)),
                speed: Stat::of(it(|r| r.result.mean_speed)),
                saturations: rs
                    .iter()
                    .map(|r| r.result.summary.saturated_half_strides)
                    .sum(),
                rate_limited_steps: rs.iter().map(|r| r.result.rate_limited_steps).sum(),
            });
        }
    }
    out
}
