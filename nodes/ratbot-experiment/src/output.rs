//! `runs.csv` and the Markdown summary.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Context;
use serde::Serialize;

use crate::sweep::{Cell, RunRow, SweepConfig};

#[derive(Serialize)]
struct CsvRow<'a> {
    controller: &'a str,
    stride_frequency: f64,
    frequency_index: u32,
    repeat: u32,
    seed: u64,
    /// rad: mean over half strides of |mean roll in the half stride|.
    mean_roll: f64,
    /// rad: the same for pitch.
    mean_pitch: f64,
    /// rad: mean over half strides of the mean pitch (signed; + is nose down).
    signed_pitch: f64,
    /// m: mean |dis| at mid-stance, from the actual servo positions.
    mean_abs_dis_mid_stance: f64,
    /// Half strides in which balance-spine asked for more than alpha.
    saturations: usize,
    /// Steps in which a servo was held back by its speed limit.
    rate_limited_steps: usize,
    half_strides: usize,
    /// m/s.
    mean_speed: f64,
}

pub fn write_csv(path: &Path, rows: &[RunRow]) -> anyhow::Result<()> {
    let mut w =
        csv::Writer::from_path(path).with_context(|| format!("creating {}", path.display()))?;
    for r in rows {
        let s = &r.result.summary;
        w.serialize(CsvRow {
            controller: r.controller.name(),
            stride_frequency: r.spec.stride_frequency,
            frequency_index: r.frequency_index,
            repeat: r.repeat,
            seed: r.spec.seed,
            mean_roll: s.mean_roll,
            mean_pitch: s.mean_pitch,
            signed_pitch: s.signed_pitch,
            mean_abs_dis_mid_stance: s.mean_abs_dis_mid_stance,
            saturations: s.saturated_half_strides,
            rate_limited_steps: r.result.rate_limited_steps,
            half_strides: s.half_strides,
            mean_speed: r.result.mean_speed,
        })?;
    }
    w.flush()?;
    Ok(())
}

fn deg(x: f64) -> f64 {
    x.to_degrees()
}

/// The Markdown summary: per frequency, each controller's mean (min-max) over repeats.
pub fn summary_markdown(cfg: &SweepConfig, cells: &[Cell]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# ratbot-experiment summary\n\nseed {}, {} repeats, {} s simulated per run at dt = {} s, first {} half strides left out.\n\
         Angles in degrees: mean over repeats (min-max); roll and pitch are the mean over half strides of |half-stride mean|, \
         `pitch±` the signed mean (+ nose down). |dis| in mm at mid-stance. `sat`: half strides with balance-spine saturated; \
         `rate-lim`: steps with a servo at its speed limit (all repeats).\n",
        cfg.seed, cfg.repeats, cfg.duration, cfg.dt, cfg.settle_half_strides
    );
    let _ = writeln!(
        s,
        "| f (Hz) | controller | roll (deg) | pitch (deg) | pitch± (deg) | abs dis (mm) | speed (m/s) | sat | rate-lim |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for f in &cfg.frequencies {
        for &c in &cfg.controllers {
            let Some(cell) = cells
                .iter()
                .find(|x| x.controller == c && x.frequency == *f)
            else {
                continue;
            };
            let _ = writeln!(
                s,
                "| {:.1} | {} | {:.2} ({:.2}-{:.2}) | {:.2} ({:.2}-{:.2}) | {:+.2} | {:.2} | {:.3} | {} | {} |",
                f,
                c.name(),
                deg(cell.roll.mean),
                deg(cell.roll.min),
                deg(cell.roll.max),
                deg(cell.pitch.mean),
                deg(cell.pitch.min),
                deg(cell.pitch.max),
                deg(cell.signed_pitch.mean),
                cell.dis.mean * 1000.0,
                cell.speed.mean,
                cell.saturations,
                cell.rate_limited_steps
            );
        }
    }
    let _ = writeln!(s, "\n## Lowest roll per frequency\n");
    let mut wins = vec![0; cfg.controllers.len()];
    for f in &cfg.frequencies {
        let best = cells
            .iter()
            .filter(|x| x.frequency == *f)
            .min_by(|a, b| a.roll.mean.total_cmp(&b.roll.mean));
        if let Some(b) = best {
            if let Some(k) = cfg.controllers.iter().position(|&c| c == b.controller) {
                wins[k] += 1;
            }
            let _ = writeln!(
                s,
                "- {f:.1} Hz: {} ({:.2} deg)",
                b.controller.name(),
                deg(b.roll.mean)
            );
        }
    }
    for (c, w) in cfg.controllers.iter().zip(wins) {
        if c.is_balance() {
            let _ = writeln!(
                s,
                "\n{} has the lowest mean roll at {w} of {} frequencies.",
                c.name(),
                cfg.frequencies.len()
            );
        }
    }
    s
}
