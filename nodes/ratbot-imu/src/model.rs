//! The supported chips, by name: a leaf that the errors, the trait and the drivers all
//! name ([`crate::chips`] says what each chip is).

use std::fmt;

/// The supported chips.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Model {
    /// Bosch BNO055: accelerometer, gyroscope, magnetometer and on-chip fusion.
    Bno055,
    /// InvenSense MPU-6050: accelerometer and gyroscope, no fusion used here.
    Mpu6050,
}

impl Model {
    /// Config spelling.
    pub fn name(self) -> &'static str {
        match self {
            Model::Bno055 => "bno055",
            Model::Mpu6050 => "mpu6050",
        }
    }
}

impl fmt::Display for Model {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Model::Bno055 => "BNO055",
            Model::Mpu6050 => "MPU-6050",
        })
    }
}
