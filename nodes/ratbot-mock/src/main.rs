//! `ratbot-mock`: the simulated robot on DDS. Follows `/joint_commands` (servo targets of
//! the 8 leg joints and the spine), steps ratbot-sim at `--rate` and publishes
//! `/joint_states`, `/imu/data` (sensor-data QoS) and ground truth on `/sim/odom` at that
//! rate; in real time by default, `--speed` times faster (or slower) on request.
//!
//! Stamps: wall clock at start plus simulated time (equal to wall clock at `--speed 1`).

mod body;
mod command;
mod convert;
mod faults;
mod viz;

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Result, ensure};
use clap::Parser;
use ratbot_core::RobotDescription;
use ratbot_core::gait::{self, GaitGeneratorState, GaitParams};
use ratbot_node::ratbot_msgs::{
    builtin_interfaces::Time, nav_msgs::Odometry, sensor_msgs::Imu, sensor_msgs::JointState,
};
use ratbot_node::{
    Every, NodeArgs, NodeBuilder, ParamDecl, Rate, Shutdown, Status, Throttle, bounded,
    init_logging, qos,
};
use ratbot_sim::{SimInputs, SimModel, SimParams, joint_vector};

use crate::faults::FaultPlan;

#[derive(Parser)]
#[command(
    version,
    about = "Simulated rat robot: servos, body tilt and IMU on DDS"
)]
struct Cli {
    #[command(flatten)]
    node: NodeArgs,
    /// Simulation rate, Hz; every step is published.
    #[arg(long, default_value_t = 500.0)]
    rate: f64,
    /// Simulated seconds per wall second (1 = real time).
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Seed of the random initial state and the IMU noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Robot description TOML [default: ratbot-core's rat_robot.toml].
    #[arg(long)]
    robot: Option<PathBuf>,
    /// Simulation parameters TOML [default: ratbot-sim's sim.toml].
    #[arg(long)]
    sim_params: Option<PathBuf>,
    /// The body: the reduced model or the MuJoCo twin (needs a build with `--features mujoco`).
    #[arg(long, value_enum, default_value = "reduced")]
    sim: body::SimKind,
    /// Stop after this many simulated seconds.
    #[arg(long)]
    duration: Option<f64>,
    /// Fault: publish no /imu/data from START for DURATION simulated seconds (`START:DURATION`).
    #[arg(long, value_name = "START:DURATION")]
    fault_imu_dropout: Option<String>,
    /// Fault: this joint's servo sticks where it is (repeatable).
    #[arg(long, value_name = "JOINT")]
    fault_stuck_joint: Vec<String>,
    /// When the stuck joints stick, simulated seconds.
    #[arg(long, default_value_t = 0.0)]
    fault_stuck_at: f64,
    /// Fault: add this to every IMU channel's noise standard deviation (rad, rad/s, m/s^2).
    #[arg(long, default_value_t = 0.0)]
    fault_imu_noise: f64,
    /// When the extra noise starts, simulated seconds.
    #[arg(long, default_value_t = 0.0)]
    fault_noise_at: f64,
}

/// Largest `/joint_commands` sample taken (serialized CDR bytes); larger ones are refused
/// before decoding. The gait and spine send about 400 bytes.
const MAX_JOINT_COMMAND_BYTES: usize = 8192;

/// At most this many simulation steps are caught up in one tick after an overrun; beyond
/// it the simulation falls behind the wall clock (and says so in diagnostics).
const MAX_CATCH_UP: u64 = 50;

fn plan(cli: &Cli) -> Result<FaultPlan> {
    ensure!(
        cli.fault_imu_noise.is_finite() && cli.fault_imu_noise >= 0.0,
        "--fault-imu-noise must be >= 0"
    );
    Ok(FaultPlan {
        imu_dropout: cli
            .fault_imu_dropout
            .as_deref()
            .map(|s| faults::parse_window("--fault-imu-dropout", s))
            .transpose()?,
        stuck: faults::stuck_joints(&cli.fault_stuck_joint)?,
        stuck_at: cli.fault_stuck_at,
        extra_noise: cli.fault_imu_noise,
        noise_at: cli.fault_noise_at,
    })
}

fn main() -> Result<()> {
    ratbot_node::run(node_main())
}

async fn node_main() -> Result<()> {
    init_logging()?;
    let cli: Cli = ratbot_node::parse_cli(|c: &mut Cli| &mut c.node)?;
    ensure!(
        cli.rate.is_finite() && cli.rate > 0.0 && cli.rate <= 5000.0,
        "--rate must be in (0, 5000] Hz"
    );
    ensure!(
        cli.speed.is_finite() && cli.speed > 0.0 && cli.speed <= 100.0,
        "--speed must be in (0, 100]"
    );
    let faults = plan(&cli)?;
    let robot = RobotDescription::load(cli.robot.as_deref())?;
    let params = match &cli.sim_params {
        Some(p) => SimParams::from_file(p)?,
        None => SimParams::default(),
    };
    let model = SimModel::new(&robot, params.clone());

    // Until the first command the servos hold the standing pose.
    let gait_params = GaitParams::from_robot(&robot);
    let standing = gait::evaluate(&gait_params, &GaitGeneratorState::at_phase(0.0));
    let legs = gait::joint_targets(&robot, &gait_params, &standing)
        .map_err(|(leg, e)| anyhow::anyhow!("standing pose of {}: {e}", leg.name()))?;
    let mut targets = joint_vector(&legs, 0.0);
    let mut sim = body::Body::new(cli.sim, &robot, &params, &targets, cli.seed)?;

    let mut node = NodeBuilder::new("ratbot_mock")
        .args(&cli.node)
        .param(
            ParamDecl::double("rate", cli.rate)
                .read_only()
                .description("Hz, simulation rate"),
        )
        .param(ParamDecl::double("speed", cli.speed).read_only())
        .param(ParamDecl::integer("seed", cli.seed as i64).read_only())
        .build()?;
    let commands = node.subscription_limited::<JointState>(
        "/joint_commands",
        qos::reliable(),
        MAX_JOINT_COMMAND_BYTES,
    )?;
    let joints_pub = node.publisher::<JointState>("/joint_states", qos::reliable())?;
    let imu_pub = node.publisher::<Imu>("/imu/data", qos::sensor_data())?;
    let odom_pub = node.publisher::<Odometry>("/sim/odom", qos::sensor_data())?;
    let diag = node.diagnostics()?;
    let shutdown = Shutdown::on_signals()?;

    let dt = 1.0 / cli.rate;
    let mut rate = Rate::new(cli.rate * cli.speed);
    let origin_ns = ratbot_node::clock::wall_ns();
    let stamp = |t: f64| Time::from_nanos(origin_ns + (t * 1e9).round() as i64);
    let mut viz = viz::Viz::new(&mut node, &robot, stamp(0.0))?;
    let mut refused_total = 0u64;
    let mut commands_total = 0u64;
    let mut refusal_log = Throttle::new(Duration::from_millis(200));
    let mut imu_withheld = 0u64;
    let mut behind = 0u64;
    let mut status_due = Every::second();
    if faults.any() {
        tracing::warn!(?faults, "fault injection armed");
    }
    tracing::info!(
        sim = ?cli.sim,
        rate = cli.rate,
        speed = cli.speed,
        seed = cli.seed,
        "mock running"
    );

    loop {
        tokio::select! {
            _ = shutdown.wait() => break,
            tick = rate.tick() => {
                while let Some((msg, _)) = commands.try_recv() {
                    commands_total += 1;
                    let (_, refused) = command::apply(&msg, &mut targets);
                    if refused.is_empty() {
                        continue;
                    }
                    refused_total += refused.len() as u64;
                    // One line and one diagnostic at most every 200 ms, each a summary of
                    // bounded size (a count, the first few names, the first reason) however
                    // many joints the message names; the counters say how many.
                    if let Some(held) = refusal_log.ready() {
                        let joints = bounded::summarize(refused.iter().map(|r| r.joint()));
                        let first = bounded::truncate(&refused[0].to_string(), bounded::MAX_REASON_BYTES);
                        tracing::error!(message_joints = msg.name.len(), messages_not_logged = held, "joint command partly refused: {joints}; first: {first}");
                        let _ = diag.publish([Status::error("joint_commands", &format!("refused {} of {} joints; first: {first}", refused.len(), msg.name.len()))
                            .kv("joints", joints)
                            .kv("refused_total", refused_total)]);
                    }
                }
                let steps = 1 + tick.missed.min(MAX_CATCH_UP);
                behind += tick.missed - tick.missed.min(MAX_CATCH_UP);
                let mut out = None;
                for _ in 0..steps {
                    let inputs = SimInputs { targets, faults: faults.at(sim.time()) };
                    out = Some(sim.step(&inputs, dt));
                }
                let Some(out) = out else { continue };
                let t = stamp(out.time);
                // One datagram per reader a step (the recorder takes every topic).
                ratbot_node::coalesce(|| {
                    joints_pub.publish_or_warn(convert::joint_states(&out, t));
                    if faults.imu_dropped(out.time) {
                        imu_withheld += 1;
                    } else {
                        let extra = faults.at(out.time).extra_imu_noise;
                        imu_pub.publish_or_warn(convert::imu(&out, &params, extra, t));
                    }
                    // The trunk's pose: the twin's own (x, y, height), the reduced model's walked x.
                    let trunk = sim.trunk_pose(&out, model.stance_height);
                    let mut odom = convert::odometry(&out, model.stance_height, t);
                    let p = trunk.translation.vector;
                    (odom.pose.pose.position.x, odom.pose.pose.position.y, odom.pose.pose.position.z) = (p.x, p.y, p.z);
                    odom_pub.publish_or_warn(odom);
                    if let Some(v) = viz.as_mut() {
                        v.publish(&out, &trunk, t);
                    }
                });

                if status_due.due() {
                    let stats = rate.stats();
                    let active = faults.active(out.time);
                    let mut statuses = vec![Status::ok("sim", "running")
                        .kv("sim_time", format!("{:.3}", out.time))
                        .kv("commands", commands_total)
                        .kv("refused_joints_total", refused_total)
                        .kv("dropped_command_samples", commands.bad_samples())
                        .kv("oversized_command_samples", commands.oversized_samples())
                        .kv("missed_ticks", stats.missed)
                        .kv("steps_behind_wall_clock", behind)];
                    if !active.is_empty() {
                        statuses.push(Status::warn("faults", &format!("injected: {}", active.join(", "))));
                    }
                    if faults.imu_dropped(out.time) {
                        statuses.push(Status::error("imu", "dropout (fault injected): /imu/data withheld")
                            .kv("withheld", imu_withheld));
                    }
                    let _ = diag.publish(statuses);
                }
                if cli.duration.is_some_and(|d| out.time >= d) {
                    tracing::info!(sim_time = out.time, "duration reached");
                    break;
                }
            }
        }
    }
    tracing::info!("mock stopped");
    drop((commands, joints_pub, imu_pub, odom_pub, diag));
    node.close().await;
    Ok(())
}
