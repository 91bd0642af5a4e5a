//! URDF of the robot for viewers (RViz, Foxglove), generated from the same description
//! and layout as the MJCF, and the transforms of its links from joint positions (what
//! `robot_state_publisher` would compute), so a node can publish `/tf` itself.
//!
//! Frames: `base_link` is the trunk (the centre of the shoulder joints, REP-103), as on
//! `/sim/odom`. The spine is the MJCF's hinge chain; its joints `spine_1..n` mimic the
//! joint `spine` (the flexion R on `/joint_states`) with multiplier `2 / n`. `spine` itself
//! turns a massless `spine_servo` link at the spine's start, the servo's spool: viewers
//! need a joint of that name for the mimic joints to follow.

use std::fmt::Write;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use ratbot_core::RobotDescription;
use ratbot_core::gait::Leg;
use ratbot_sim::joints::{JOINT_COUNT, JOINT_NAMES, SPINE};

use crate::config::{TwinConfig, TwinError};
use crate::mjcf::{Layout, side, spine_hinge_name};

#[derive(Debug, Clone, PartialEq)]
pub enum JointKind {
    Fixed,
    /// Driven by `/joint_states` entry `source` (index into `JOINT_NAMES`) times `scale`.
    Revolute {
        lower: f64,
        upper: f64,
        source: usize,
        scale: f64,
    },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    pub parent: String,
    pub child: String,
    pub origin: Vector3<f64>,
    pub axis: Vector3<f64>,
    pub kind: JointKind,
}

/// The robot's kinematic tree, parents before children.
#[derive(Debug, Clone)]
pub struct Tree {
    pub joints: Vec<Joint>,
    /// Link name -> visual (a box's half sizes, or a sphere's radius).
    visuals: Vec<(String, Visual)>,
}

#[derive(Debug, Clone, Copy)]
enum Visual {
    Box(Vector3<f64>, Vector3<f64>),
    Rod(f64, f64),
    Sphere(f64),
    None,
}

pub const BASE_LINK: &str = "base_link";
pub const IMU_LINK: &str = "imu_link";

impl Tree {
    pub fn new(robot: &RobotDescription, cfg: &TwinConfig) -> Result<Self, TwinError> {
        let layout = Layout::new(robot, cfg)?;
        let b = &robot.body;
        let h = cfg.shape.body_height;
        let mut joints = Vec::new();
        let mut visuals = vec![(
            BASE_LINK.to_string(),
            Visual::Box(
                Vector3::new(-b.l_b / 2.0, 0.0, h / 2.0),
                Vector3::new(b.l_b / 2.0, b.l_fh, h / 2.0),
            ),
        )];
        let p = cfg.imu_position;
        joints.push(Joint {
            name: "imu_joint".into(),
            parent: BASE_LINK.into(),
            child: IMU_LINK.into(),
            origin: Vector3::new(p[0], p[1], p[2]),
            axis: Vector3::x(),
            kind: JointKind::Fixed,
        });
        visuals.push((IMU_LINK.into(), Visual::None));
        let [lo, hi] = robot.spine.limits;
        joints.push(Joint {
            name: JOINT_NAMES[SPINE].into(),
            parent: BASE_LINK.into(),
            child: "spine_servo".into(),
            origin: Vector3::new(-b.l_b, 0.0, h),
            axis: Vector3::z(),
            kind: JointKind::Revolute {
                lower: lo,
                upper: hi,
                source: SPINE,
                scale: 1.0,
            },
        });
        visuals.push(("spine_servo".into(), Visual::None));
        let legs = |joints: &mut Vec<Joint>,
                    visuals: &mut Vec<(String, Visual)>,
                    leg: Leg,
                    parent: &str,
                    at: Vector3<f64>| {
            let links = if leg.is_fore() {
                robot.fore_links()
            } else {
                robot.hind_links()
            };
            let n = leg.name();
            let i = leg as usize;
            joints.push(Joint {
                name: format!("{n}_hip"),
                parent: parent.into(),
                child: format!("{n}_thigh"),
                origin: at,
                axis: -Vector3::y(),
                kind: JointKind::Revolute {
                    lower: links.hip_limits[0],
                    upper: links.hip_limits[1],
                    source: 2 * i,
                    scale: 1.0,
                },
            });
            visuals.push((format!("{n}_thigh"), Visual::Rod(links.thigh, 0.003)));
            joints.push(Joint {
                name: format!("{n}_knee"),
                parent: format!("{n}_thigh"),
                child: format!("{n}_shank"),
                origin: Vector3::new(0.0, 0.0, -links.thigh),
                axis: -Vector3::y(),
                kind: JointKind::Revolute {
                    lower: links.knee_limits[0],
                    upper: links.knee_limits[1],
                    source: 2 * i + 1,
                    scale: 1.0,
                },
            });
            visuals.push((format!("{n}_shank"), Visual::Rod(links.shank, 0.0025)));
            joints.push(Joint {
                name: format!("{n}_foot_joint"),
                parent: format!("{n}_shank"),
                child: format!("{n}_foot"),
                origin: Vector3::new(0.0, 0.0, -links.shank),
                axis: Vector3::x(),
                kind: JointKind::Fixed,
            });
            visuals.push((format!("{n}_foot"), Visual::Sphere(cfg.shape.foot_radius)));
        };
        for leg in [Leg::Lf, Leg::Rf] {
            legs(
                &mut joints,
                &mut visuals,
                leg,
                BASE_LINK,
                Vector3::new(0.0, side(leg) * b.l_fh, 0.0),
            );
        }
        let n = layout.hinge_at.len();
        let mut parent = BASE_LINK.to_string();
        let mut at = 0.0;
        for (k, s) in layout.hinge_at.iter().enumerate() {
            let child = format!("vertebra_{}", k + 1);
            let origin = if k == 0 {
                Vector3::new(-b.l_b - s, 0.0, 0.0)
            } else {
                Vector3::new(-(s - at), 0.0, 0.0)
            };
            at = *s;
            joints.push(Joint {
                name: spine_hinge_name(k),
                parent: parent.clone(),
                child: child.clone(),
                origin,
                axis: Vector3::z(),
                kind: JointKind::Revolute {
                    lower: 4.0 * lo / n as f64,
                    upper: 4.0 * hi / n as f64,
                    source: SPINE,
                    scale: 2.0 / n as f64,
                },
            });
            let seg = b.l_s / n as f64;
            visuals.push((
                child.clone(),
                Visual::Box(
                    Vector3::new(0.0, 0.0, h / 2.0),
                    Vector3::new(seg / 2.5, b.l_hh.min(b.l_fh) / 2.0, h / 4.0),
                ),
            ));
            parent = child;
        }
        let last = layout.hinge_at.last().copied().unwrap_or(0.0);
        joints.push(Joint {
            name: "hind_joint".into(),
            parent: parent.clone(),
            child: "hind".into(),
            origin: Vector3::new(-(b.l_s - last), 0.0, 0.0),
            axis: Vector3::x(),
            kind: JointKind::Fixed,
        });
        visuals.push((
            "hind".into(),
            Visual::Box(
                Vector3::new(0.0, 0.0, h / 2.0),
                Vector3::new(cfg.shape.hind_length / 2.0, b.l_hh, h / 2.0),
            ),
        ));
        for leg in [Leg::Lh, Leg::Rh] {
            legs(
                &mut joints,
                &mut visuals,
                leg,
                "hind",
                Vector3::new(0.0, side(leg) * b.l_hh, 0.0),
            );
        }
        Ok(Tree { joints, visuals })
    }

    /// The URDF text.
    pub fn urdf(&self) -> String {
        let mut x = String::new();
        let w = &mut x;
        let _ = writeln!(
            w,
            "<?xml version=\"1.0\"?>\n<!-- Generated by ratbot-twin from the robot description; do not edit: edit the TOML. -->\n<robot name=\"ratbot\">"
        );
        for (name, v) in &self.visuals {
            let _ = writeln!(w, "  <link name=\"{name}\">");
            let vis = |w: &mut String, origin: Vector3<f64>, geom: String| {
                let _ = writeln!(
                    w,
                    "    <visual>\n      <origin xyz=\"{} {} {}\" rpy=\"0 0 0\"/>\n      <geometry>{geom}</geometry>\n    </visual>",
                    origin.x, origin.y, origin.z
                );
            };
            match v {
                Visual::Box(c, half) => vis(
                    w,
                    *c,
                    format!(
                        "<box size=\"{} {} {}\"/>",
                        2.0 * half.x,
                        2.0 * half.y,
                        2.0 * half.z
                    ),
                ),
                Visual::Rod(len, r) => vis(
                    w,
                    Vector3::new(0.0, 0.0, -len / 2.0),
                    format!("<cylinder radius=\"{r}\" length=\"{len}\"/>"),
                ),
                Visual::Sphere(r) => vis(w, Vector3::zeros(), format!("<sphere radius=\"{r}\"/>")),
                Visual::None => {}
            }
            let _ = writeln!(w, "  </link>");
        }
        for j in &self.joints {
            let kind = match j.kind {
                JointKind::Fixed => "fixed",
                JointKind::Revolute { .. } => "revolute",
            };
            let _ = writeln!(
                w,
                "  <joint name=\"{}\" type=\"{kind}\">\n    <parent link=\"{}\"/>\n    <child link=\"{}\"/>\n    <origin xyz=\"{} {} {}\" rpy=\"0 0 0\"/>",
                j.name, j.parent, j.child, j.origin.x, j.origin.y, j.origin.z
            );
            if let JointKind::Revolute {
                lower,
                upper,
                source,
                scale,
            } = j.kind
            {
                let _ = writeln!(
                    w,
                    "    <axis xyz=\"{} {} {}\"/>\n    <limit lower=\"{lower}\" upper=\"{upper}\" effort=\"1\" velocity=\"20\"/>",
                    j.axis.x, j.axis.y, j.axis.z
                );
                if JOINT_NAMES[source] != j.name {
                    let _ = writeln!(
                        w,
                        "    <mimic joint=\"{}\" multiplier=\"{scale}\" offset=\"0\"/>",
                        JOINT_NAMES[source]
                    );
                }
            }
            let _ = writeln!(w, "  </joint>");
        }
        let _ = writeln!(w, "</robot>");
        x
    }

    /// `(parent, child, transform)` of every fixed joint (for `/tf_static`).
    pub fn static_transforms(&self) -> Vec<(&str, &str, Isometry3<f64>)> {
        self.joints
            .iter()
            .filter(|j| j.kind == JointKind::Fixed)
            .map(|j| {
                (
                    j.parent.as_str(),
                    j.child.as_str(),
                    Isometry3::from_parts(Translation3::from(j.origin), UnitQuaternion::identity()),
                )
            })
            .collect()
    }

    /// `(parent, child, transform)` of every moving joint at the joint positions `q`
    /// (`JOINT_NAMES` order, the spine as its flexion R), for `/tf`.
    pub fn moving_transforms(&self, q: &[f64; JOINT_COUNT]) -> Vec<(&str, &str, Isometry3<f64>)> {
        self.joints
            .iter()
            .filter_map(|j| match j.kind {
                JointKind::Revolute { source, scale, .. } => {
                    let angle = q[source] * scale;
                    let rot = UnitQuaternion::from_scaled_axis(j.axis * angle);
                    Some((
                        j.parent.as_str(),
                        j.child.as_str(),
                        Isometry3::from_parts(Translation3::from(j.origin), rot),
                    ))
                }
                JointKind::Fixed => None,
            })
            .collect()
    }
}
