//! `ratbot-imu --config imu.toml`: an IMU on Linux I2C to `/imu/data` (sensor_msgs/Imu,
//! sensor-data QoS) and `/diagnostics`.

use std::path::PathBuf;

use anyhow::{Context, anyhow};
use clap::Parser;
use linux_embedded_hal::{Delay, I2cdev};
use ratbot_imu::{
    ImuChip, ImuError, ImuSensor,
    acquisition::{AcquisitionConfig, ImuDevice, ImuOutput, Pipeline},
    bno055::Bno055Sensor,
    config::ImuConfig,
    fusion::Fusion,
    health::Target,
    mpu6050::{GyroBias, Mpu6050Sensor},
};
use ratbot_node::{DeviceThread, NodeArgs, NodeBuilder, Shutdown, init_logging, qos};

#[derive(Parser)]
#[command(about = "IMU node of the ratbot (BNO055 or MPU-6050 on Linux I2C)")]
struct Cli {
    #[command(flatten)]
    node: NodeArgs,
    /// Config file (TOML): bus, model, address, rate, mounting, frame_id, covariances.
    #[arg(long)]
    config: PathBuf,
    /// Diagnostics rate, Hz.
    #[arg(long, default_value_t = 1.0)]
    diagnostics_hz: f64,
}

/// Opens the bus and sets the chip up; every call is a fresh try.
fn open(cfg: &ImuConfig) -> Result<Box<dyn ImuSensor>, ImuError> {
    let i2c = I2cdev::new(&cfg.bus).map_err(|e| ImuError::Open {
        path: cfg.bus.clone(),
        reason: e.to_string(),
    })?;
    let mut delay = Delay;
    Ok(match cfg.model {
        ImuChip::Bno055 => Box::new(Bno055Sensor::init(
            i2c,
            cfg.address,
            cfg.bno055_mode,
            &mut delay,
        )?),
        ImuChip::Mpu6050 => {
            let s = Mpu6050Sensor::init(i2c, cfg.address, cfg.mpu6050, &mut delay)?;
            match s.gyro_bias() {
                GyroBias::Off => tracing::info!("gyro bias calibration off"),
                GyroBias::Measured(b) => tracing::info!(
                    "gyro bias {:.4} {:.4} {:.4} rad/s subtracted",
                    b.x,
                    b.y,
                    b.z
                ),
                GyroBias::Rejected(spread) => tracing::warn!(
                    "gyro bias not calibrated: the robot moved during start-up ({spread:.3} rad/s spread); keep it still when the node starts"
                ),
            }
            Box::new(s)
        }
    })
}

fn main() -> anyhow::Result<()> {
    ratbot_node::run(node_main())
}

async fn node_main() -> anyhow::Result<()> {
    init_logging().map_err(|e| anyhow!("{e}"))?;
    let cli: Cli = ratbot_node::parse_cli(|c: &mut Cli| &mut c.node).map_err(|e| anyhow!("{e}"))?;
    let cfg = ImuConfig::load(&cli.config)?;
    let target = Target {
        bus: cfg.bus.clone(),
        model: cfg.model,
        address: cfg.address,
    };

    let mut node = NodeBuilder::new("imu").args(&cli.node).build()?;
    let imu_pub = node
        .publisher::<ratbot_node::ratbot_msgs::sensor_msgs::Imu>("/imu/data", qos::sensor_data())?;
    let diag = node.diagnostics()?.with_hardware_id(&target.describe());
    let shutdown = Shutdown::on_signals()?;

    let pipeline = Pipeline {
        mounting: cfg.mounting,
        fusion: cfg
            .fusion
            .map(|k| Fusion::new(k, 1.0 / cfg.rate_hz, cfg.init_from_accel)),
        frame_id: cfg.frame_id.clone(),
        covariance: cfg.covariance,
    };
    let acq = AcquisitionConfig {
        rate_hz: cfg.rate_hz,
        diagnostics_hz: cli.diagnostics_hz,
        ..AcquisitionConfig::default()
    };
    let (out_tx, mut out_rx) = tokio::sync::mpsc::unbounded_channel::<ImuOutput>();
    let device = ImuDevice::new(target, move || open(&cfg), pipeline, acq);
    let backoff = device.backoff();
    // Err only when the ROS side is gone, i.e. shutting down.
    let reader = DeviceThread::spawn("imu-read", device, backoff, move |o| {
        let _ = out_tx.send(o);
    })
    .context("cannot start the IMU thread")?;

    tracing::info!(node = node.fully_qualified_name(), "running");
    loop {
        tokio::select! {
            _ = shutdown.wait() => break,
            o = out_rx.recv() => match o {
                Some(ImuOutput::Imu(m)) => {
                    // Best effort topic: a full queue drops the sample, which is what
                    // sensor-data QoS means; no reason to stop.
                    if let Err(e) = imu_pub.publish(*m) {
                        tracing::debug!("imu/data: {e}");
                    }
                }
                Some(ImuOutput::Diagnostics(s)) => {
                    if let Err(e) = diag.publish(s) {
                        tracing::debug!("diagnostics: {e}");
                    }
                }
                None => break,
            }
        }
    }
    let _ = tokio::task::spawn_blocking(move || reader.stop()).await;
    drop((imu_pub, diag));
    node.close().await;
    tracing::info!("stopped");
    Ok(())
}
