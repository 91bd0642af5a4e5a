//! `ratbot-servo-bridge --map servo_map.toml`: `/joint_commands` and `/estop` in,
//! `/joint_states` and `/diagnostics` out, servos on a serial bus.

use std::{
    path::{Path, PathBuf},
    time::Duration,
};

use anyhow::{Context, bail};
use clap::Parser;
use ratbot_node::clock::stamp_now;
use ratbot_node::{
    DeviceThread, NodeArgs, NodeBuilder, Shutdown, init_logging, qos,
    ratbot_msgs::{
        sensor_msgs::JointState,
        std_msgs::{Bool, Header},
    },
};
use ratbot_servo::{ControlConfig, ServoMap, WatchdogAction, latency};
use ratbot_servo_bridge::servo_bus::{BridgeConfig, BridgeInput, BridgeOutput, ServoBus};

#[derive(Parser)]
#[command(about = "DYNAMIXEL servo bridge of the ratbot")]
struct Cli {
    #[command(flatten)]
    node: NodeArgs,
    /// Servo map file (TOML).
    #[arg(long)]
    map: PathBuf,
    /// Override the map's serial port.
    #[arg(long)]
    port: Option<String>,
    /// Control loop rate, Hz.
    #[arg(long, default_value_t = 200.0)]
    rate: f64,
    /// Fastest goal motion, rad/s (step limit = this / rate).
    #[arg(long, default_value_t = 4.0)]
    max_velocity: f64,
    /// No command for this long trips the watchdog, ms.
    #[arg(long, default_value_t = 250)]
    watchdog_ms: u64,
    /// What the watchdog does: hold or torque_off.
    #[arg(long, default_value = "hold")]
    watchdog_action: WatchdogAction,
    /// Leave torque on when the bridge stops (default: off).
    #[arg(long)]
    keep_torque_on_exit: bool,
    /// Diagnostics rate, Hz.
    #[arg(long, default_value_t = 2.0)]
    diagnostics_hz: f64,
}

/// Checks (and lowers) the USB latency timer; returns the value in force, which every
/// transaction's timeout must allow for.
fn check_latency(port: &str) -> Duration {
    let ms = match latency::check_and_set(Path::new(port), Path::new("/sys"), 1) {
        latency::Latency::NotApplicable => {
            tracing::info!(port, "no USB-serial latency timer on this port");
            0
        }
        latency::Latency::Ok { ms } => {
            tracing::info!(port, ms, "USB latency timer ok");
            ms
        }
        latency::Latency::Set { from, to } => {
            tracing::info!(port, from, to, "USB latency timer lowered");
            to
        }
        latency::Latency::CannotSet { ms, fix, .. } => {
            tracing::warn!(
                port,
                ms,
                "USB latency timer is {ms} ms: request/response loops stall near {} Hz; {fix}",
                1000 / (2 * ms.max(1))
            );
            ms
        }
    };
    Duration::from_millis(u64::from(ms))
}

fn main() -> anyhow::Result<()> {
    ratbot_node::run(node_main())
}

async fn node_main() -> anyhow::Result<()> {
    init_logging().map_err(|e| anyhow::anyhow!("{e}"))?;
    let cli: Cli =
        ratbot_node::parse_cli(|c: &mut Cli| &mut c.node).map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut map = ServoMap::load(&cli.map)?;
    if let Some(p) = &cli.port {
        map.bus.port = p.clone();
    }
    if !(cli.rate.is_finite() && cli.rate > 0.0 && cli.rate <= 2000.0) {
        bail!("--rate must be in (0, 2000] Hz");
    }
    let latency_timer = check_latency(&map.bus.port);

    let mut node = NodeBuilder::new("servo_bridge").args(&cli.node).build()?;
    let cmd_sub = node.subscription::<JointState>("/joint_commands", qos::reliable())?;
    let estop_sub = node.subscription::<Bool>("/estop", qos::reliable())?;
    let states = node.publisher::<JointState>("/joint_states", qos::reliable())?;
    let diag = node
        .diagnostics()?
        .with_hardware_id(&format!("servo bus {}", map.bus.port));
    let shutdown = Shutdown::on_signals()?;

    let cfg = BridgeConfig {
        control: ControlConfig {
            rate_hz: cli.rate,
            max_velocity: cli.max_velocity,
            watchdog_timeout: Duration::from_millis(cli.watchdog_ms),
            watchdog_action: cli.watchdog_action,
        },
        diagnostics_hz: cli.diagnostics_hz,
        torque_off_on_exit: !cli.keep_torque_on_exit,
        latency_timer,
        ..BridgeConfig::default()
    };
    let (out_tx, mut out_rx) = tokio::sync::mpsc::unbounded_channel::<BridgeOutput>();
    let bus = ServoBus::new(map, cfg);
    let backoff = bus.backoff();
    let control = DeviceThread::spawn("servo-control", bus, backoff, move |o| {
        let _ = out_tx.send(o);
    })
    .context("cannot start the control thread")?;

    loop {
        // Biased: an e-stop or a shutdown is taken before anything else that is ready.
        tokio::select! {
            biased;
            _ = shutdown.wait() => break,
            (m, _) = estop_sub.recv() => {
                control.input(BridgeInput::Estop(m.data));
            }
            (m, _) = cmd_sub.recv() => {
                control.input(BridgeInput::Command { names: m.name, positions: m.position });
            }
            o = out_rx.recv() => match o {
                Some(BridgeOutput::JointStates { names, positions }) => {
                    let msg = JointState {
                        header: Header { stamp: stamp_now(), frame_id: String::new() },
                        name: names,
                        position: positions,
                        velocity: Vec::new(),
                        effort: Vec::new(),
                    };
                    if let Err(e) = states.publish(msg) {
                        tracing::debug!("joint_states: {e}");
                    }
                }
                Some(BridgeOutput::Diagnostics(s)) => {
                    if let Err(e) = diag.publish(s) {
                        tracing::debug!("diagnostics: {e}");
                    }
                }
                // The control thread ended by itself: a fatal bring-up error, below.
                None => break,
            }
        }
    }
    let result = tokio::task::spawn_blocking(move || control.stop()).await;
    drop((cmd_sub, estop_sub, states, diag));
    node.close().await;
    match result {
        Ok(Ok(())) => Ok(()),
        Ok(Err(e)) => bail!("{e}"),
        Err(e) => bail!("the control thread could not be joined: {e}"),
    }
}
