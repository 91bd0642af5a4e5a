//! Shared by the test files: a list of every message type, and a serde trick that reads a
//! struct's field names (declaration order) from its derived `Deserialize`.

use std::cell::RefCell;

use ratbot_msgs::RosMessage;
use serde::de::{self, Deserializer, Visitor};

/// Calls `$f::<T>()` for every message type in the crate; a type missing here is caught
/// by `every_msg_file_has_a_type` in messages.rs.
#[macro_export]
macro_rules! for_each_type {
    ($f:ident) => {{
        use ratbot_msgs::*;
        vec![
            $f::<builtin_interfaces::Time>(),
            $f::<builtin_interfaces::Duration>(),
            $f::<std_msgs::Header>(),
            $f::<std_msgs::Bool>(),
            $f::<std_msgs::String>(),
            $f::<geometry_msgs::Quaternion>(),
            $f::<geometry_msgs::Vector3>(),
            $f::<geometry_msgs::Point>(),
            $f::<geometry_msgs::Pose>(),
            $f::<geometry_msgs::Twist>(),
            $f::<geometry_msgs::PoseWithCovariance>(),
            $f::<geometry_msgs::TwistWithCovariance>(),
            $f::<geometry_msgs::Transform>(),
            $f::<geometry_msgs::TransformStamped>(),
            $f::<tf2_msgs::TFMessage>(),
            $f::<sensor_msgs::Imu>(),
            $f::<sensor_msgs::JointState>(),
            $f::<nav_msgs::Odometry>(),
            $f::<diagnostic_msgs::DiagnosticArray>(),
            $f::<diagnostic_msgs::DiagnosticStatus>(),
            $f::<diagnostic_msgs::KeyValue>(),
            $f::<rcl_interfaces::Log>(),
            $f::<ratbot::GaitCommand>(),
            $f::<ratbot::GaitState>(),
            $f::<ratbot::SpineState>(),
        ]
    }};
}

/// A deserializer that only records the `fields` serde passes to `deserialize_struct`.
struct FieldNames<'a>(&'a RefCell<Vec<&'static str>>);

#[derive(Debug)]
struct Stop;
impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("stop")
    }
}
impl std::error::Error for Stop {}
impl de::Error for Stop {
    fn custom<T: std::fmt::Display>(_: T) -> Self {
        Stop
    }
}

impl<'de> Deserializer<'de> for FieldNames<'_> {
    type Error = Stop;
    fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Stop> {
        Err(Stop)
    }
    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        _: V,
    ) -> Result<V::Value, Stop> {
        self.0.borrow_mut().extend_from_slice(fields);
        Err(Stop)
    }
    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
        option unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier
        ignored_any
    }
}

/// The Rust struct's field names, in declaration order.
pub fn struct_fields<T: RosMessage>() -> Vec<&'static str> {
    let cell = RefCell::new(Vec::new());
    let _ = T::deserialize(FieldNames(&cell));
    cell.into_inner()
}
