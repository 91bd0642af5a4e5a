//! `ratbot-gait`: the trot generator at a fixed rate. Publishes `/gait/state` and the leg
//! targets on `/joint_commands`; follows `/gait/command` and its ROS 2 parameters.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Result;
use clap::Parser;
use ratbot_control::GaitShell;
use ratbot_control::command::{self, CommandLimits};
use ratbot_core::RobotDescription;
use ratbot_node::ratbot_msgs::ratbot::{GaitCommand, GaitState};
use ratbot_node::ratbot_msgs::sensor_msgs::JointState;
use ratbot_node::{
    Every, NodeArgs, NodeBuilder, ParamDecl, ParamMirror, ParameterValue, Rate, Refusals, Shutdown,
    Status, Throttle, TickLog, init_logging, qos,
};

#[derive(Parser)]
#[command(version, about = "Trot gait generator node")]
struct Cli {
    #[command(flatten)]
    node: NodeArgs,
    /// Robot description (TOML); default: the checked-in rat robot.
    #[arg(long)]
    robot: Option<PathBuf>,
    /// Gait loop rate, Hz.
    #[arg(long, default_value_t = 200.0)]
    rate: f64,
    /// Stride frequency at start, Hz (0 stands).
    #[arg(long, default_value_t = 0.0)]
    stride_frequency: f64,
    /// Highest stride frequency a command or parameter may ask for, Hz.
    #[arg(long, default_value_t = CommandLimits::DEFAULT_MAX_STRIDE_FREQUENCY)]
    max_stride_frequency: f64,
    /// Write every loop tick (`<index> <late_ns>`) to this file, for benchmarks.
    #[arg(long)]
    timing_log: Option<PathBuf>,
    /// Opt-in command lease, s: with no valid /gait/command (or stride_frequency
    /// parameter change) for this long, slow to a stand (feet down) until the next one.
    #[arg(long, value_name = "SECONDS")]
    command_lease: Option<f64>,
    /// How long the lease's slow-down ramp takes from the running frequency to the floor
    /// before the stand, s.
    #[arg(long, value_name = "SECONDS", default_value_t = 1.0)]
    command_lease_ramp: f64,
}

mod report;

/// Most commands taken from the queue in one go (the rest wait for the next trip round
/// the loop, so a flood never delays a tick).
const COMMAND_BATCH: usize = 256;

fn main() -> Result<()> {
    ratbot_node::run(node_main())
}

async fn node_main() -> Result<()> {
    init_logging()?;
    let cli: Cli = ratbot_node::parse_cli(|c: &mut Cli| &mut c.node)?;
    let robot = RobotDescription::load(cli.robot.as_deref())?;
    anyhow::ensure!(
        cli.rate.is_finite() && cli.rate > 0.0 && cli.rate <= 2000.0,
        "--rate must be in (0, 2000] Hz"
    );
    let mut limits = CommandLimits::for_robot(&robot);
    limits.max_stride_frequency = cli.max_stride_frequency;
    anyhow::ensure!(
        (0.0..=limits.max_stride_frequency).contains(&cli.stride_frequency),
        "--stride-frequency must be in [0, {}] Hz",
        limits.max_stride_frequency
    );

    let origin_ns = ratbot_node::clock::wall_ns();
    let check_robot = robot.clone();
    let gait_robot = robot.clone();
    let mut gait = GaitShell::new(robot, origin_ns);
    gait.set_stride_frequency(cli.stride_frequency);

    let mut node = NodeBuilder::new("ratbot_gait")
        .args(&cli.node)
        .param(
            ParamDecl::double("stride_frequency", cli.stride_frequency)
                .range(0.0, limits.max_stride_frequency)
                .description("Hz; 0 stands"),
        )
        .param(
            ParamDecl::double("stride_length", gait.stride_length())
                .description("m, stance sweep of each foot")
                .check(move |v| match v {
                    ParameterValue::Double(l) => {
                        let mut r = check_robot.clone();
                        r.gait.stride_length = *l;
                        r.validate().map_err(|e| e.to_string())
                    }
                    _ => Err("stride_length is a double, m".into()),
                }),
        )
        .param(
            ParamDecl::double("rate", cli.rate)
                .read_only()
                .description("Hz, gait loop rate"),
        )
        .param(ParamDecl::double("max_stride_frequency", limits.max_stride_frequency).read_only())
        .build()?;
    let mut changes = node.params().subscribe();
    let state_pub = node.publisher::<GaitState>("/gait/state", qos::reliable())?;
    let joints_pub = node.publisher::<JointState>("/joint_commands", qos::reliable())?;
    let commands = node.subscription_limited::<GaitCommand>(
        "/gait/command",
        qos::reliable(),
        ratbot_control::sizes::MAX_COMMAND_BYTES,
    )?;
    let diag = node.diagnostics()?;
    let shutdown = Shutdown::on_signals()?;
    let mut rate = Rate::new(cli.rate);
    // Stamp tick n with the wall-clock time it was due (rate start + n periods), not the
    // time before the node was built, so receivers can measure latency from a stamp.
    gait = GaitShell::new(
        gait_robot,
        ratbot_node::clock::wall_ns_at(rate.start(), origin_ns),
    );
    gait.set_stride_frequency(cli.stride_frequency);
    if let Some(lease) = cli.command_lease {
        gait.set_command_lease(lease, cli.command_lease_ramp)
            .map_err(|e| anyhow::anyhow!("--command-lease: {e}"))?;
    }
    let mut tick_log = cli.timing_log.as_deref().map(TickLog::create).transpose()?;
    let period = rate.period().as_secs_f64();
    let mut commanded = 0u64;
    let mut change_log = Throttle::per_second();
    let mut mirror = ParamMirror::default();
    // At most 5 a second; one held back goes out with the next status.
    let mut refusals = Refusals::new(Duration::from_millis(200));
    let mut status_due = Every::second();
    tracing::info!(
        rate = cli.rate,
        stride_frequency = cli.stride_frequency,
        "gait running"
    );

    loop {
        // Biased: shutdown, then the control loop's tick, then parameters and commands,
        // so a flood of commands never delays a tick.
        tokio::select! {
            biased;
            _ = shutdown.wait() => break,
            tick = rate.tick() => {
                if let Some(log) = &mut tick_log {
                    log.record(&tick);
                }
                let dt = period * (1 + tick.missed) as f64;
                // One datagram per reader a tick, not one per topic and reader.
                ratbot_node::coalesce(|| {
                    for step in gait.tick(dt) {
                        state_pub.publish_or_warn(step.state);
                        match step.joints {
                            Ok(j) => joints_pub.publish_or_warn(j),
                            Err(e) => tracing::error!("no leg targets this step: {e}"),
                        }
                    }
                });
                mirror.flush_due(&node);
                report::lease_events(&diag, &mut gait);
                if status_due.due() {
                    if let Some(held) = refusals.take_held() {
                        report::refusal(&diag, held, refusals.total(), gait.stride_frequency());
                    }
                    let stats = rate.stats();
                    let s = gait.state();
                    let _ = diag.publish([Status::ok("gait", "running")
                        .kv("stride_frequency", gait.stride_frequency())
                        .kv("stride_count", s.stride_count)
                        .kv("phase", format!("{:.3}", s.phase))
                        .kv("missed_ticks", stats.missed)
                        .kv("max_late_us", stats.max_late.as_micros())
                        .kv("frequency_changes_commanded", commanded)
                        .kv("command_lease", report::lease_status(&gait))
                        .kv("refused_commands", refusals.total())
                        .kv("dropped_command_samples", commands.bad_samples())
                        .kv("oversized_command_samples", commands.oversized_samples())]);
                }
            }
            Ok(ch) = changes.recv() => match (ch.name.as_str(), &ch.value) {
                // Our own mirror update coming back: the state already moved on.
                _ if mirror.is_echo(&ch) => {}
                // A command's own parameter update comes back here: already in effect.
                ("stride_frequency", ParameterValue::Double(f)) if *f != gait.stride_frequency() => {
                    gait.command_received();
                    gait.set_stride_frequency(*f);
                    if let Some(held) = change_log.ready() {
                        tracing::info!(stride_frequency = f, changes_not_logged = held, "stride frequency set by parameter");
                    }
                }
                ("stride_length", ParameterValue::Double(l)) if *l != gait.stride_length() => {
                    if let Err(e) = gait.set_stride_length(*l) {
                        tracing::error!("stride_length {l} refused: {e}");
                    }
                }
                _ => {}
            },
            (first, _) = commands.recv() => {
                for cmd in commands.batch(first, COMMAND_BATCH) {
                    match command::validate(&cmd, &limits) {
                        // The same command again changes nothing: no parameter set, no event, no log.
                        // (It does renew the command lease.)
                        Ok(valid) if valid.stride_frequency == gait.stride_frequency() => gait.command_received(),
                        Ok(valid) => {
                            gait.command_received();
                            commanded += 1;
                            if let Some(held) = change_log.ready() {
                                tracing::info!(stride_frequency = valid.stride_frequency, changes_not_logged = held, "stride frequency commanded");
                            }
                            gait.set_stride_frequency(valid.stride_frequency);
                            // Keep `ros2 param get` truthful (within 100 ms).
                            mirror.set("stride_frequency", ParameterValue::Double(valid.stride_frequency));
                        }
                        Err(e) => {
                            if let Some(now) = refusals.refuse(e) {
                                report::refusal(&diag, now, refusals.total(), gait.stride_frequency());
                            }
                        }
                    }
                }
            }
        }
    }
    tracing::info!("gait stopped");
    if let Some(log) = tick_log {
        log.finish()?;
    }
    drop((state_pub, joints_pub, commands, diag));
    node.close().await;
    Ok(())
}
