//! Rust types vs. .msg files, CDR round trips, and golden bytes from rosbags.

mod common;

use std::fmt::Debug;

use ratbot_msgs::{
    RosMessage, all_messages,
    builtin_interfaces::Time,
    cdr::{from_cdr, to_cdr},
    diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue},
    geometry_msgs::{Quaternion, Vector3},
    msg_parser::{self, MsgSpec},
    ratbot::{GaitCommand, GaitState, SpineState},
    rcl_interfaces::Log,
    sensor_msgs::{Imu, JointState},
    std_msgs::Header,
};

fn spec<T: RosMessage>() -> MsgSpec {
    msg_parser::parse(T::PACKAGE, T::NAME, T::MSG_TEXT).unwrap()
}

/// (a) hand-written FIELDS == parsed .msg fields == the struct's serde fields, in order.
fn check_fields<T: RosMessage>() -> String {
    let parsed: Vec<(String, String)> = spec::<T>()
        .fields
        .iter()
        .map(|f| (f.name.clone(), f.ty.to_string()))
        .collect();
    let declared: Vec<(String, String)> = T::FIELDS
        .iter()
        .map(|(n, t)| ((*n).to_owned(), (*t).to_owned()))
        .collect();
    assert_eq!(declared, parsed, "{}: FIELDS vs .msg", T::ros_type_name());
    let names: Vec<&str> = T::FIELDS.iter().map(|(n, _)| *n).collect();
    assert_eq!(
        common::struct_fields::<T>(),
        names,
        "{}: struct vs FIELDS",
        T::ros_type_name()
    );
    format!("{}/{}", T::PACKAGE, T::NAME)
}

#[test]
fn fields_match_msg_files() {
    let checked = for_each_type!(check_fields);
    assert_eq!(checked.len(), 25);
}

#[test]
fn every_msg_file_has_a_type() {
    let mut typed = for_each_type!(check_fields);
    typed.sort();
    let mut files: Vec<String> = all_messages()
        .iter()
        .map(|e| format!("{}/{}", e.package, e.name))
        .collect();
    files.sort();
    assert_eq!(typed, files);
}

fn constants(spec: &MsgSpec) -> Vec<(String, u8)> {
    spec.constants
        .iter()
        .map(|c| (c.name.clone(), c.value.parse().unwrap()))
        .collect()
}

fn pairs(list: &[(&str, u8)]) -> Vec<(String, u8)> {
    list.iter().map(|(n, v)| ((*n).to_owned(), *v)).collect()
}

#[test]
fn constants_match_msg_files() {
    use GaitCommand as G;
    assert_eq!(
        constants(&spec::<G>()),
        pairs(&[
            ("NON_SPINE", G::NON_SPINE),
            ("SPINE", G::SPINE),
            ("BALANCE_SPINE", G::BALANCE_SPINE),
            ("ADAPTIVE_BALANCE_SPINE", G::ADAPTIVE_BALANCE_SPINE)
        ])
    );
    let diag = pairs(&[("DIAGONAL_LF_RH", 0), ("DIAGONAL_RF_LH", 1)]);
    assert_eq!(constants(&spec::<GaitState>()), diag);
    assert_eq!(constants(&spec::<SpineState>()), diag);
    assert_eq!(
        (GaitState::DIAGONAL_LF_RH, GaitState::DIAGONAL_RF_LH),
        (0, 1)
    );
    assert_eq!(
        (SpineState::DIAGONAL_LF_RH, SpineState::DIAGONAL_RF_LH),
        (0, 1)
    );
    use DiagnosticStatus as D;
    assert_eq!(
        constants(&spec::<D>()),
        pairs(&[
            ("OK", D::OK),
            ("WARN", D::WARN),
            ("ERROR", D::ERROR),
            ("STALE", D::STALE)
        ])
    );
    assert_eq!(
        constants(&spec::<Log>()),
        pairs(&[
            ("DEBUG", Log::DEBUG),
            ("INFO", Log::INFO),
            ("WARN", Log::WARN),
            ("ERROR", Log::ERROR),
            ("FATAL", Log::FATAL)
        ])
    );
}

#[test]
fn names() {
    assert_eq!(Imu::ros_type_name(), "sensor_msgs/msg/Imu");
    assert_eq!(Imu::dds_type_name(), "sensor_msgs::msg::dds_::Imu_");
    assert_eq!(
        GaitState::dds_type_name(),
        "ratbot_msgs::msg::dds_::GaitState_"
    );
    let n = SpineState::message_type_name();
    assert_eq!(
        (n.package_name(), n.type_name()),
        ("ratbot_msgs", "SpineState")
    );
    assert_eq!(Quaternion::default().w, 1.0, ".msg default w=1");
}

// ---- samples shared by round trip and golden tests (keep in sync with make_golden.py)

fn header(sec: i32, nanosec: u32, frame: &str) -> Header {
    Header {
        stamp: Time { sec, nanosec },
        frame_id: frame.into(),
    }
}

fn joint_state() -> JointState {
    JointState {
        header: header(12, 345_000_000, "base_link"),
        name: vec!["spine".into(), "lf_hip".into()],
        position: vec![0.25, -1.5],
        velocity: vec![0.0, 2.0],
        effort: vec![],
    }
}

fn imu() -> Imu {
    let mut av = [0.0; 9];
    av[0] = -1.0;
    Imu {
        header: header(-2, 300_000_000, "imu"),
        orientation: Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.5,
            w: 0.75,
        },
        orientation_covariance: std::array::from_fn(|i| i as f64),
        angular_velocity: Vector3 {
            x: 0.1,
            y: -0.2,
            z: 0.3,
        },
        angular_velocity_covariance: av,
        linear_acceleration: Vector3 {
            x: 0.0,
            y: 0.0,
            z: 9.81,
        },
        linear_acceleration_covariance: [0.5; 9],
    }
}

fn gait_command() -> GaitCommand {
    GaitCommand {
        stride_frequency: 1.5,
        controller: GaitCommand::BALANCE_SPINE,
        spine_amplitude: 0.35,
    }
}

fn diagnostic_array() -> DiagnosticArray {
    let kv = |k: &str, v: &str| KeyValue {
        key: k.into(),
        value: v.into(),
    };
    DiagnosticArray {
        header: header(7, 1, ""),
        status: vec![
            DiagnosticStatus {
                level: DiagnosticStatus::WARN,
                name: "ratbot/spine".into(),
                message: "near limit".into(),
                hardware_id: "servo3".into(),
                values: vec![kv("flexion", "0.61"), kv("limit", "0.7")],
            },
            DiagnosticStatus {
                level: DiagnosticStatus::OK,
                name: "ratbot/gait".into(),
                ..Default::default()
            },
        ],
    }
}

fn gait_state() -> GaitState {
    GaitState {
        header: header(3, 500, "gait"),
        stride_frequency: 2.0,
        stride_length: 0.08,
        phase: 0.75,
        stride_count: 1 << 40,
        support_diagonal: GaitState::DIAGONAL_RF_LH,
        leg_names: GaitState::leg_names(),
        stride_offset: vec![0.01, -0.02, 0.03, -0.04],
        foot_height: vec![0.0, 0.02, 0.02, 0.0],
        stance: vec![true, false, false, true],
        mid_stance_fore_offset: 0.005,
        mid_stance_hind_offset: -0.005,
    }
}

fn spine_state() -> SpineState {
    SpineState {
        header: header(3, 500, "spine"),
        controller: GaitCommand::SPINE,
        flexion: -0.2,
        balance_flexion: 0.3,
        balance_flexion_target: -0.3,
        amplitude: 0.35,
        time_scale: 1.1,
        warped_phase: 12.5,
        com_distance: 0.004,
        support_diagonal: SpineState::DIAGONAL_LF_RH,
        saturated: true,
        gait_phase: 0.25,
        stride_count: 9,
    }
}

fn round_trip<T: RosMessage>(value: &T) {
    let bytes = to_cdr(value).unwrap();
    assert_eq!(
        &bytes[..4],
        &[0, 1, 0, 0],
        "CDR little-endian encapsulation header"
    );
    let back: T = from_cdr(&bytes).unwrap();
    assert_eq!(&back, value);
}

fn round_trip_default<T: RosMessage>() {
    round_trip(&T::default());
}

/// (b) through rustdds' CDRSerializerAdapter, as ros2-client does.
#[test]
fn cdr_round_trip() {
    for_each_type!(round_trip_default);
    round_trip(&joint_state());
    round_trip(&imu());
    round_trip(&gait_command());
    round_trip(&diagnostic_array());
    round_trip(&gait_state());
    round_trip(&spine_state());
}

#[test]
fn from_cdr_rejects_bad_input_without_panicking() {
    let good = to_cdr(&gait_state()).unwrap();
    for len in 0..good.len() {
        assert!(
            from_cdr::<GaitState>(&good[..len]).is_err(),
            "truncated at {len}"
        );
    }
    let mut pl = good.clone();
    pl[1] = 3; // PL_CDR_LE: not plain CDR
    assert!(from_cdr::<GaitState>(&pl).is_err());
    let mut huge = to_cdr(&JointState::default()).unwrap();
    huge[20..24].copy_from_slice(&u32::MAX.to_le_bytes()); // absurd sequence length
    assert!(from_cdr::<JointState>(&huge).is_err());
}

fn golden<T: RosMessage + Debug>(file: &str, value: &T) {
    let path = format!("{}/tests/golden/{file}", env!("CARGO_MANIFEST_DIR"));
    let expected = std::fs::read(&path).unwrap();
    assert_eq!(to_cdr(value).unwrap(), expected, "{file}: ours vs rosbags");
    assert_eq!(
        &from_cdr::<T>(&expected).unwrap(),
        value,
        "{file}: decoding rosbags' bytes"
    );
}

/// (c) bytes from an independent serializer (rosbags, tests/golden/make_golden.py).
#[test]
fn golden_bytes_from_rosbags() {
    golden("joint_state.bin", &joint_state());
    golden("imu.bin", &imu());
    golden("gait_command.bin", &gait_command());
    golden("diagnostic_array.bin", &diagnostic_array());
}
