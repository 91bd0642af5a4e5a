//! The robot for viewers: the URDF on `/robot_description` (std_msgs/String, reliable
//! transient local depth 1, as robot_state_publisher offers it), the fixed links on
//! `/tf_static` (transient local) and, at `TF_RATE`, `odom -> base_link` from the trunk
//! pose plus every moving link from the joint positions on `/tf` (tf2_msgs/TFMessage).
//! So Foxglove's 3D panel and RViz show the robot moving, live and from a recording.

use anyhow::Result;
use nalgebra::Isometry3;
use ratbot_core::RobotDescription;
use ratbot_node::ratbot_msgs::{
    builtin_interfaces::Time,
    geometry_msgs::{Quaternion, Transform, TransformStamped, Vector3},
    std_msgs::{self, Header},
    tf2_msgs::TFMessage,
};
use ratbot_node::{RatNode, TypedPublisher, qos};
use ratbot_sim::SimOutput;
use ratbot_twin::urdf::{BASE_LINK, Tree};

use crate::convert::ODOM_FRAME;

/// `/tf` messages per simulated second.
pub const TF_RATE: f64 = 50.0;

pub struct Viz {
    tree: Tree,
    tf: TypedPublisher<TFMessage>,
    // Kept so late joiners get the transient-local samples.
    _description: TypedPublisher<std_msgs::String>,
    _tf_static: TypedPublisher<TFMessage>,
    next_tf: f64,
}

fn stamped(stamp: Time, parent: &str, child: &str, t: &Isometry3<f64>) -> TransformStamped {
    let v = t.translation.vector;
    let q = t.rotation;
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

impl Viz {
    /// Publishes the URDF and the static transforms once; `None` (with a warning) for a
    /// robot file without a `[twin]` table, whose link shapes are unknown.
    pub fn new(node: &mut RatNode, robot: &RobotDescription, stamp: Time) -> Result<Option<Self>> {
        let cfg = match ratbot_twin::TwinConfig::from_robot(robot) {
            Ok(c) => c,
            Err(e) => {
                tracing::warn!("no /robot_description or /tf: {e}");
                return Ok(None);
            }
        };
        let tree = Tree::new(robot, &cfg)?;
        let description =
            node.publisher::<std_msgs::String>("/robot_description", qos::latched())?;
        description.publish(std_msgs::String { data: tree.urdf() })?;
        let tf_static = node.publisher::<TFMessage>("/tf_static", qos::latched())?;
        tf_static.publish(TFMessage {
            transforms: tree
                .static_transforms()
                .iter()
                .map(|(p, c, t)| stamped(stamp, p, c, t))
                .collect(),
        })?;
        let tf = node.publisher::<TFMessage>("/tf", qos::reliable())?;
        Ok(Some(Viz {
            tree,
            tf,
            _description: description,
            _tf_static: tf_static,
            next_tf: 0.0,
        }))
    }

    /// `/tf` at `TF_RATE`: the trunk in `odom` and the moving links.
    pub fn publish(&mut self, out: &SimOutput, trunk: &Isometry3<f64>, stamp: Time) {
        if out.time + 1e-9 < self.next_tf {
            return;
        }
        self.next_tf = out.time + 1.0 / TF_RATE;
        let mut transforms = vec![stamped(stamp, ODOM_FRAME, BASE_LINK, trunk)];
        transforms.extend(
            self.tree
                .moving_transforms(&out.position)
                .iter()
                .map(|(p, c, t)| stamped(stamp, p, c, t)),
        );
        if let Err(e) = self.tf.publish(TFMessage { transforms }) {
            tracing::warn!("{e}");
        }
    }
}
