//! `ratbot-spine`: the spine controller. For every `/gait/state` it publishes
//! `/spine/state` and the `spine` target on `/joint_commands`; it follows `/gait/command`
//! and its ROS 2 parameters `controller` and `spine_amplitude`.

mod report;

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Result;
use clap::Parser;
use ratbot_control::SpineShell;
use ratbot_control::command::{self, CommandLimits};
use ratbot_control::sizes;
use ratbot_core::{ControllerKind, RobotDescription};
use ratbot_node::ratbot_msgs::geometry_msgs::Point;
use ratbot_node::ratbot_msgs::ratbot::{GaitCommand, GaitState, SpineState};
use ratbot_node::ratbot_msgs::sensor_msgs::{Imu, JointState};
use ratbot_node::{
    Every, NodeArgs, NodeBuilder, ParamDecl, ParamMirror, ParameterValue, Refusals, Shutdown,
    Status, Throttle, init_logging, qos,
};

#[derive(Parser)]
#[command(version, about = "Spine balance controller node")]
struct Cli {
    #[command(flatten)]
    node: NodeArgs,
    /// Robot description (TOML); default: the checked-in rat robot.
    #[arg(long)]
    robot: Option<PathBuf>,
    /// Controller at start: non-spine, spine, balance-spine or adaptive-balance-spine.
    #[arg(long, default_value = "balance-spine")]
    controller: ControllerKind,
    /// Spine amplitude alpha at start, rad (default: the robot's).
    #[arg(long)]
    amplitude: Option<f64>,
    /// adaptive-balance-spine's parts: both, lag (servo lag compensation only) or com (CoM
    /// estimation from the IMU only).
    #[arg(long, default_value = "both", value_parser = ["both", "lag", "com"])]
    adaptive_parts: String,
    /// Highest stride frequency a command may ask for, Hz (commands above are refused).
    #[arg(long, default_value_t = CommandLimits::DEFAULT_MAX_STRIDE_FREQUENCY)]
    max_stride_frequency: f64,
}

/// Most commands taken from the queue in one go.
const COMMAND_BATCH: usize = 256;

fn main() -> Result<()> {
    ratbot_node::run(node_main())
}

async fn node_main() -> Result<()> {
    init_logging()?;
    let cli: Cli = ratbot_node::parse_cli(|c: &mut Cli| &mut c.node)?;
    let robot = RobotDescription::load(cli.robot.as_deref())?;
    let mut limits = CommandLimits::for_robot(&robot);
    limits.max_stride_frequency = cli.max_stride_frequency;
    let [a_min, a_max] = limits.amplitude_range;
    let amplitude = cli.amplitude.unwrap_or(robot.spine.alpha);
    anyhow::ensure!(
        (a_min..=a_max).contains(&amplitude),
        "--amplitude must be in [{a_min}, {a_max}] rad"
    );
    let mut spine = SpineShell::new(robot, cli.controller, amplitude);
    spine.set_adaptive_parts(cli.adaptive_parts != "com", cli.adaptive_parts != "lag");

    let mut node = NodeBuilder::new("ratbot_spine")
        .args(&cli.node)
        .param(
            ParamDecl::string("controller", cli.controller.name())
                .description("non-spine, spine, balance-spine or adaptive-balance-spine")
                .check(|v| match v {
                    ParameterValue::String(s) => s.parse::<ControllerKind>().map(|_| ()),
                    _ => Err("controller is a string: non-spine, spine, balance-spine or adaptive-balance-spine".into()),
                }),
        )
        .param(
            ParamDecl::double("spine_amplitude", amplitude)
                .range(a_min, a_max)
                .description("rad, alpha"),
        )
        .param(ParamDecl::double("max_stride_frequency", limits.max_stride_frequency).read_only())
        .build()?;
    let mut changes = node.params().subscribe();
    let state_pub = node.publisher::<SpineState>("/spine/state", qos::reliable())?;
    let joint_pub = node.publisher::<JointState>("/joint_commands", qos::reliable())?;
    let gait_states = node.subscription_limited::<GaitState>(
        "/gait/state",
        qos::reliable(),
        sizes::MAX_GAIT_STATE_BYTES,
    )?;
    let commands = node.subscription_limited::<GaitCommand>(
        "/gait/command",
        qos::reliable(),
        sizes::MAX_COMMAND_BYTES,
    )?;
    // Feedback for adaptive-balance-spine: the body's roll and the measured spine.
    let imu =
        node.subscription_limited::<Imu>("/imu/data", qos::sensor_data(), sizes::MAX_IMU_BYTES)?;
    let joint_states = node.subscription_limited::<JointState>(
        "/joint_states",
        qos::reliable(),
        sizes::MAX_JOINT_STATE_BYTES,
    )?;
    // The adaptive controller's CoM estimate (REP-103 shoulder frame: x forward, y left).
    let com_pub = node.publisher::<Point>("/spine/com_estimate", qos::reliable())?;
    let diag = node.diagnostics()?;
    let shutdown = Shutdown::on_signals()?;
    let mut commanded = 0u64;
    let mut answered = 0u64;
    let mut bad_states = Throttle::per_second();
    let mut solve_errors = Throttle::per_second();
    let mut change_log = Throttle::per_second();
    let mut mirror = ParamMirror::default();
    // At most 5 a second; one held back goes out with the next status.
    let mut refusals = Refusals::new(Duration::from_millis(200));
    let mut status_due = Every::second();
    tracing::info!(
        controller = cli.controller.name(),
        amplitude,
        "spine running"
    );

    loop {
        // Biased: shutdown, then gait states (each answered at once), then parameters and
        // commands, so a flood of commands never delays an answer.
        tokio::select! {
            biased;
            _ = shutdown.wait() => break,
            (gs, _) = gait_states.recv() => match spine.on_gait_state(&gs) {
                Ok(step) => {
                    if let Some(e) = &step.balance_error
                        && let Some(held) = solve_errors.ready()
                    {
                        tracing::error!(held_back = held, "balance solve failed, aiming at R(t_b) = 0: {e}");
                        let _ = diag.publish([Status::error("balance", &e.to_string())]);
                    }
                    answered += 1;
                    // One datagram per reader (the recorder takes both), not one per topic.
                    ratbot_node::coalesce(|| {
                        if let Err(e) = state_pub.publish(step.state) {
                            tracing::warn!("{e}");
                        }
                        if let Err(e) = joint_pub.publish(step.joint) {
                            tracing::warn!("{e}");
                        }
                    });
                }
                Err(e) => {
                    if let Some(held) = bad_states.ready() {
                        tracing::error!(held_back = held, "gait state refused: {e}");
                        let _ = diag.publish([Status::warn("gait_state", &format!("refused: {e}"))]);
                    }
                }
            },
            // A command's own parameter updates come back here: already in effect, silent.
            Ok(ch) = changes.recv() => match (ch.name.as_str(), &ch.value) {
                // Our own mirror update coming back: the state already moved on.
                _ if mirror.is_echo(&ch) => {}
                ("controller", ParameterValue::String(s)) => {
                    if let Ok(c) = s.parse()
                        && c != spine.controller()
                    {
                        spine.set_controller(c);
                        if let Some(held) = change_log.ready() {
                            tracing::info!(controller = s.as_str(), changes_not_logged = held, "controller set by parameter");
                        }
                    }
                }
                ("spine_amplitude", ParameterValue::Double(a)) if *a != spine.amplitude() => {
                    spine.set_amplitude(*a);
                    if let Some(held) = change_log.ready() {
                        tracing::info!(amplitude = a, changes_not_logged = held, "amplitude set by parameter");
                    }
                }
                _ => {}
            },
            (first, _) = commands.recv() => {
                for cmd in commands.batch(first, COMMAND_BATCH) {
                    match command::validate(&cmd, &limits) {
                        // The same command again changes nothing: no parameter set, no event, no log.
                        Ok(valid) if (valid.controller, valid.amplitude) == (spine.controller(), spine.amplitude()) => {}
                        Ok(valid) => {
                            commanded += 1;
                            if let Some(held) = change_log.ready() {
                                tracing::info!(controller = valid.controller.name(), amplitude = valid.amplitude, changes_not_logged = held, "spine commanded");
                            }
                            spine.apply(&valid);
                            // Keep `ros2 param get` truthful (within 100 ms).
                            mirror.set("controller", ParameterValue::String(valid.controller.name().into()));
                            mirror.set("spine_amplitude", ParameterValue::Double(valid.amplitude));
                        }
                        Err(e) => {
                            if let Some(now) = refusals.refuse(e) {
                                report::refusal(&diag, now, refusals.total(), &spine);
                            }
                        }
                    }
                }
            }
            // Feedback for adaptive-balance-spine: buffered, used at the next gait state.
            (m, _) = imu.recv() => spine.on_imu(&m),
            (m, _) = joint_states.recv() => spine.on_joint_states(&m),
            // Wakes at least every 250 ms (100 ms while a parameter update waits).
            _ = tokio::time::sleep(Duration::from_millis(if mirror.is_pending() { 100 } else { 250 })) => {}
        }
        mirror.flush_due(&node);
        if status_due.due() {
            if let Some(held) = refusals.take_held() {
                report::refusal(&diag, held, refusals.total(), &spine);
            }
            report::status(
                &diag,
                &com_pub,
                &spine,
                report::Counts {
                    answered,
                    commanded,
                    refused: refusals.total(),
                    undecodable_gait_states: gait_states.bad_samples(),
                    undecodable_commands: commands.bad_samples(),
                    oversized_gait_states: gait_states.oversized_samples(),
                    oversized_commands: commands.oversized_samples(),
                },
            );
        }
    }
    tracing::info!("spine stopped");
    drop((
        state_pub,
        joint_pub,
        com_pub,
        gait_states,
        commands,
        imu,
        joint_states,
        diag,
    ));
    node.close().await;
    Ok(())
}
