//! `ratbot-model`: the kinematic model and the balance solution from the command line.

mod report;

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand, ValueEnum};
use ratbot_core::{Diagonal, RobotDescription};

#[derive(Parser)]
#[command(
    version,
    about = "Explore the rat robot's spine-flexion model (Huang et al., ICRA 2024)"
)]
struct Cli {
    /// Robot description (TOML); default: the checked-in rat robot.
    #[arg(long, global = true)]
    robot: Option<PathBuf>,
    /// Print JSON named by the paper's symbols instead of text.
    #[arg(long, global = true)]
    json: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Footholds P_f, P_h and the CoM distance dis for given stride offsets and flexion.
    Footholds {
        /// l_f: fore foot x relative to the shoulder, m.
        #[arg(long, allow_hyphen_values = true)]
        fore_stride: f64,
        /// l_h: hind foot x relative to the hip, m.
        #[arg(long, allow_hyphen_values = true)]
        hind_stride: f64,
        /// R: spinal flexion, rad.
        #[arg(long, allow_hyphen_values = true)]
        flexion: f64,
        #[arg(long, value_enum, default_value = "lf-rh")]
        diagonal: DiagonalArg,
    },
    /// The mid-stance balance solution R(t_b), R', k1, k2 and dis for both diagonals.
    Balance {
        /// Stride frequency, Hz.
        #[arg(long, allow_hyphen_values = true)]
        stride_frequency: f64,
        /// Stride length, m (default: the robot's).
        #[arg(long, allow_hyphen_values = true)]
        stride_length: Option<f64>,
        /// Spine amplitude alpha, rad (default: the robot's).
        #[arg(long, allow_hyphen_values = true)]
        amplitude: Option<f64>,
    },
    /// The MuJoCo twin's MJCF, generated from the robot description (its `[twin]` table
    /// and every length, the CoM and the joint limits of the kinematic model).
    Mjcf {
        /// Write to this file instead of standard output.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// The URDF for viewers (what the mocks publish on /robot_description).
    Urdf {
        /// Write to this file instead of standard output.
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum DiagonalArg {
    LfRh,
    RfLh,
}

impl From<DiagonalArg> for Diagonal {
    fn from(d: DiagonalArg) -> Self {
        match d {
            DiagonalArg::LfRh => Diagonal::LfRh,
            DiagonalArg::RfLh => Diagonal::RfLh,
        }
    }
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    let robot = RobotDescription::load(cli.robot.as_deref())?;
    match cli.command {
        Command::Footholds {
            fore_stride,
            hind_stride,
            flexion,
            diagonal,
        } => {
            for (name, v) in [
                ("--fore-stride", fore_stride),
                ("--hind-stride", hind_stride),
                ("--flexion", flexion),
            ] {
                if !v.is_finite() {
                    bail!("{name} must be a finite number, got {v}");
                }
            }
            let r = report::footholds(&robot, diagonal.into(), fore_stride, hind_stride, flexion);
            print(cli.json, &r, report::footholds_text)
        }
        Command::Balance {
            stride_frequency,
            stride_length,
            amplitude,
        } => {
            if !(stride_frequency.is_finite() && stride_frequency > 0.0) {
                bail!("--stride-frequency must be a positive number of Hz, got {stride_frequency}");
            }
            let mut robot = robot;
            if let Some(l) = stride_length {
                robot.gait.stride_length = l;
            }
            if let Some(a) = amplitude {
                robot.spine.alpha = a;
            }
            robot
                .validate()
                .context("--stride-length / --amplitude do not fit this robot")?;
            let r = report::balance(&robot, stride_frequency)?;
            print(cli.json, &r, report::balance_text)
        }
        Command::Urdf { out } => {
            let cfg = ratbot_twin::TwinConfig::from_robot(&robot)?;
            let xml = ratbot_twin::urdf::Tree::new(&robot, &cfg)?.urdf();
            match out {
                Some(path) => std::fs::write(&path, xml)
                    .with_context(|| format!("writing {}", path.display()))?,
                None => print!("{xml}"),
            }
            Ok(())
        }
        Command::Mjcf { out } => {
            let cfg = ratbot_twin::TwinConfig::from_robot(&robot)?;
            let xml = ratbot_twin::mjcf::generate(&robot, &cfg)?;
            match out {
                Some(path) => std::fs::write(&path, xml)
                    .with_context(|| format!("writing {}", path.display()))?,
                None => print!("{xml}"),
            }
            Ok(())
        }
    }
}

fn print<T: serde::Serialize>(json: bool, value: &T, text: fn(&T) -> String) -> Result<()> {
    if json {
        println!("{}", serde_json::to_string_pretty(value)?);
    } else {
        print!("{}", text(value));
    }
    Ok(())
}
