//! `ratbot-viz`: the robot for viewers where no simulator knows the pose (the real robot).
//! Publishes the URDF generated from the robot description on `/robot_description`
//! (std_msgs/String, reliable transient local depth 1, as robot_state_publisher offers it),
//! the fixed links on `/tf_static`, and at `--rate` on `/tf` (tf2_msgs/TFMessage):
//! `odom -> base_link` at the standing height, turned by the IMU's orientation (no
//! position estimate: x and y stay 0), and every link from the latest `/joint_states`.
//! Joints it has not heard of yet stay at 0; unknown names are ignored and counted.

use std::path::PathBuf;

use anyhow::{Result, ensure};
use clap::Parser;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use ratbot_core::RobotDescription;
use ratbot_node::clock::stamp_now as now;
use ratbot_node::ratbot_msgs::{
    builtin_interfaces::Time,
    geometry_msgs::{Quaternion, Transform, TransformStamped, Vector3},
    sensor_msgs::{Imu, JointState},
    std_msgs::{self, Header},
    tf2_msgs::TFMessage,
};
use ratbot_node::{NodeArgs, NodeBuilder, Rate, Shutdown, init_logging, qos};
use ratbot_sim::joints::{JOINT_COUNT, joint_index};
use ratbot_twin::urdf::{BASE_LINK, Tree};

#[derive(Parser)]
#[command(
    version,
    about = "URDF on /robot_description and /tf from /joint_states and /imu/data"
)]
struct Cli {
    #[command(flatten)]
    node: NodeArgs,
    /// Robot description TOML [default: ratbot-core's rat_robot.toml].
    #[arg(long)]
    robot: Option<PathBuf>,
    /// `/tf` messages per second.
    #[arg(long, default_value_t = 50.0)]
    rate: f64,
}

/// Largest `/joint_states` and `/imu/data` samples taken (serialized bytes).
const MAX_SAMPLE_BYTES: usize = 8192;

fn stamped(stamp: Time, parent: &str, child: &str, t: &Isometry3<f64>) -> TransformStamped {
    let (v, q) = (t.translation.vector, t.rotation);
    TransformStamped {
        header: Header {
            stamp,
            frame_id: parent.to_string(),
        },
        child_frame_id: child.to_string(),
        transform: Transform {
            translation: Vector3 {
                x: v.x,
                y: v.y,
                z: v.z,
            },
            rotation: Quaternion {
                x: q.i,
                y: q.j,
                z: q.k,
                w: q.w,
            },
        },
    }
}

/// The IMU's orientation as the trunk's, or `None` for a non-finite or zero quaternion.
fn attitude(q: &Quaternion) -> Option<UnitQuaternion<f64>> {
    let raw = nalgebra::Quaternion::new(q.w, q.x, q.y, q.z);
    let n = raw.norm();
    (n.is_finite() && n > 1e-6).then(|| UnitQuaternion::from_quaternion(raw))
}

fn main() -> Result<()> {
    ratbot_node::run(node_main())
}

async fn node_main() -> Result<()> {
    init_logging()?;
    let cli: Cli = ratbot_node::parse_cli(|c: &mut Cli| &mut c.node)?;
    ensure!(
        cli.rate.is_finite() && cli.rate > 0.0 && cli.rate <= 1000.0,
        "--rate must be in (0, 1000] Hz"
    );
    let robot = RobotDescription::load(cli.robot.as_deref())?;
    let cfg = ratbot_twin::TwinConfig::from_robot(&robot)?;
    let tree = Tree::new(&robot, &cfg)?;
    let height = robot.gait.stance_height + cfg.shape.foot_radius;

    let mut node = NodeBuilder::new("ratbot_viz").args(&cli.node).build()?;
    let joints = node.subscription_limited::<JointState>(
        "/joint_states",
        qos::reliable(),
        MAX_SAMPLE_BYTES,
    )?;
    let imu =
        node.subscription_limited::<Imu>("/imu/data", qos::sensor_data(), MAX_SAMPLE_BYTES)?;
    let description = node.publisher::<std_msgs::String>("/robot_description", qos::latched())?;
    description.publish(std_msgs::String { data: tree.urdf() })?;
    let tf_static = node.publisher::<TFMessage>("/tf_static", qos::latched())?;
    let t0 = now();
    tf_static.publish(TFMessage {
        transforms: tree
            .static_transforms()
            .iter()
            .map(|(p, c, t)| stamped(t0, p, c, t))
            .collect(),
    })?;
    let tf = node.publisher::<TFMessage>("/tf", qos::reliable())?;
    let shutdown = Shutdown::on_signals()?;
    let mut rate = Rate::new(cli.rate);
    let mut q = [0.0; JOINT_COUNT];
    let mut trunk = UnitQuaternion::identity();
    let mut unknown = 0u64;
    let mut warned = false;
    tracing::info!(rate = cli.rate, "viz running");
    loop {
        tokio::select! {
            _ = shutdown.wait() => break,
            _ = rate.tick() => {
                while let Some((m, _)) = joints.try_recv() {
                    for (name, p) in m.name.iter().zip(&m.position) {
                        match joint_index(name) {
                            Some(i) if p.is_finite() => q[i] = *p,
                            _ => unknown += 1,
                        }
                    }
                }
                while let Some((m, _)) = imu.try_recv() {
                    if let Some(a) = attitude(&m.orientation) {
                        trunk = a;
                    }
                }
                if unknown > 0 && !warned {
                    warned = true;
                    tracing::warn!(unknown, "/joint_states names a joint this robot does not have, or a non-finite position (ignored)");
                }
                let stamp = now();
                let base = Isometry3::from_parts(Translation3::new(0.0, 0.0, height), trunk);
                let mut transforms = vec![stamped(stamp, "odom", BASE_LINK, &base)];
                transforms.extend(tree.moving_transforms(&q).iter().map(|(p, c, t)| stamped(stamp, p, c, t)));
                if let Err(e) = tf.publish(TFMessage { transforms }) {
                    tracing::warn!("{e}");
                }
            }
        }
    }
    drop((joints, imu, description, tf_static, tf));
    node.close().await;
    Ok(())
}
