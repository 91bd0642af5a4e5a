//! The twin's part of the robot description and the generated MJCF (no MuJoCo needed).

use ratbot_core::RobotDescription;
use ratbot_core::robot::DEFAULT_ROBOT_TOML;
use ratbot_twin::mjcf::{self, Layout, hinge_positions};
use ratbot_twin::{TwinConfig, TwinError};

const NERMO: &str = include_str!("../../ratbot-core/config/nermo_class.toml");

fn refusal(text: &str) -> String {
    let robot = match RobotDescription::from_toml_str(text) {
        Ok(r) => r,
        Err(e) => return e.to_string(),
    };
    match TwinConfig::from_robot(&robot) {
        Ok(_) => panic!("the twin accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn both_robot_files_build() {
    for text in [DEFAULT_ROBOT_TOML, NERMO] {
        let robot = RobotDescription::from_toml_str(text).unwrap();
        let cfg = TwinConfig::from_robot(&robot).unwrap();
        let xml = mjcf::generate(&robot, &cfg).unwrap();
        assert!(xml.contains("<fixed name=\"spine\""));
        assert_eq!(
            xml.matches("type=\"hinge\" axis=\"0 0 1\"").count(),
            cfg.spine_hinges as usize
        );
    }
}

#[test]
fn nermo_front_body_com_is_where_the_model_has_it() {
    let robot = RobotDescription::from_toml_str(NERMO).unwrap();
    let cfg = TwinConfig::from_robot(&robot).unwrap();
    let layout = Layout::new(&robot, &cfg).unwrap();
    // NeRmo: the front body is centred 0.04 behind the shoulders.
    assert!(
        (layout.front_com.x + 0.040).abs() < 1e-3,
        "{:?}",
        layout.front_com
    );
}

#[test]
fn hinges_span_the_spine_symmetrically() {
    for n in 2..10 {
        let h = hinge_positions(0.075, n);
        assert_eq!(h.len(), n as usize);
        let e = 0.075 / (2.0 * (n as f64 + 1.0));
        assert!((h[0] - e).abs() < 1e-15 && (0.075 - h[n as usize - 1] - e).abs() < 1e-15);
    }
}

#[test]
fn a_robot_without_twin_table_is_refused() {
    let cut = DEFAULT_ROBOT_TOML.split("\n[twin]").next().unwrap();
    let robot = RobotDescription::from_toml_str(cut).unwrap();
    assert!(matches!(
        TwinConfig::from_robot(&robot),
        Err(TwinError::Missing)
    ));
}

#[test]
fn refusals_name_the_field() {
    let cases = [
        // A leg servo too weak to hold the robot up on two feet.
        (
            ("torque = 0.18\nspeed = 12.0", "torque = 0.01\nspeed = 12.0"),
            "twin.leg_servo.torque",
        ),
        // A spine servo that cannot bend the spine to +-alpha.
        (
            ("torque = 0.18\nspeed = 10.0", "torque = 0.05\nspeed = 10.0"),
            "twin.spine_servo.torque",
        ),
        (
            ("spine_hinges = 6", "spine_hinges = 1"),
            "twin.spine_hinges",
        ),
        (("front = 0.24", "front = -0.24"), "twin.mass.front"),
        (("front = 0.24", "front = nan"), "twin.mass.front"),
        (
            ("foot_radius = 0.004", "foot_radius = 0.03"),
            "twin.shape.foot_radius",
        ),
        (("impratio = 3.0", "impratio = 3.0\nnoslip = 5"), "noslip"),
        (("timestep = 0.002", "timestep = 0.05"), "twin.timestep"),
        (
            ("impratio = 3.0", "impratio = 3.0\ncondim = 5"),
            "twin.contact.condim",
        ),
        // So light a front body cannot bring the CoM forward to cx.
        (("front = 0.24", "front = 0.01"), "body.cx"),
        // A leg that cannot reach the ground from the stance height.
        (
            ("stance_height = 0.050", "stance_height = 0.070"),
            "legs.fore_*",
        ),
    ];
    for ((from, to), field) in cases {
        assert!(DEFAULT_ROBOT_TOML.contains(from), "{from}");
        let msg = refusal(&DEFAULT_ROBOT_TOML.replacen(from, to, 1));
        assert!(msg.contains(field), "{field}: {msg}");
    }
}

/// The URDF, read back by an independent parser (urdf-rs): every link and joint, the mimic
/// spine, and the feet where the kinematic model puts them at the standing pose.
#[test]
fn urdf_parses_and_its_feet_are_the_kinematic_models() {
    use ratbot_core::gait::Leg;
    use ratbot_sim::joints::JOINT_COUNT;
    use ratbot_twin::urdf::Tree;
    for text in [DEFAULT_ROBOT_TOML, NERMO] {
        let robot = RobotDescription::from_toml_str(text).unwrap();
        let cfg = TwinConfig::from_robot(&robot).unwrap();
        let tree = Tree::new(&robot, &cfg).unwrap();
        let parsed = urdf_rs::read_from_string(&tree.urdf()).expect("urdf-rs parses it");
        let n = cfg.spine_hinges as usize;
        // base, imu, spine servo, 4 x (thigh, shank, foot), n vertebrae, hind.
        assert_eq!(parsed.links.len(), 3 + 12 + n + 1);
        assert_eq!(parsed.joints.len(), parsed.links.len() - 1);
        let mimics = parsed
            .joints
            .iter()
            .filter(|j| j.mimic.as_ref().is_some_and(|m| m.joint == "spine"))
            .count();
        assert_eq!(mimics, n);
        for name in ratbot_sim::JOINT_NAMES {
            assert!(parsed.joints.iter().any(|j| j.name == name), "{name}");
        }

        // Forward kinematics through the tree's transforms at a bent pose.
        let layout = Layout::new(&robot, &cfg).unwrap();
        let mut q = [0.0; JOINT_COUNT];
        for (i, j) in layout.stand.iter().enumerate() {
            q[2 * i] = j.hip;
            q[2 * i + 1] = j.knee;
        }
        q[8] = robot.spine.limits[1] * 0.8;
        let mut pose = std::collections::HashMap::new();
        pose.insert("base_link".to_string(), nalgebra::Isometry3::identity());
        let mut all = tree.static_transforms();
        all.extend(tree.moving_transforms(&q));
        // Parents before children: apply in the tree's joint order.
        for j in &tree.joints {
            let (_, _, t) = all
                .iter()
                .find(|(p, c, _)| *p == j.parent && *c == j.child)
                .unwrap();
            let parent = pose[&j.parent];
            pose.insert(j.child.clone(), parent * t);
        }
        let geo = robot.geometry();
        let fh = ratbot_core::geometry::footholds(
            &geo,
            ratbot_core::Diagonal::LfRh,
            robot.gait.fore_neutral_x,
            robot.gait.hind_neutral_x,
            q[8],
        );
        for (leg, want) in [(Leg::Lf, fh.fore), (Leg::Rh, fh.hind)] {
            let p = pose[&format!("{}_foot", leg.name())].translation.vector;
            let e = ((p.x - want.x).powi(2) + (-p.y - want.y).powi(2)).sqrt();
            assert!(e < 0.5e-3, "{}: {p:?} vs {want:?}", leg.name());
            assert!((p.z + robot.gait.stance_height).abs() < 1e-9);
        }
    }
}
