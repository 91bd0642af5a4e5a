//! What each supported chip is, from its driver's own constants: the one place that knows
//! every driver (the [`crate::sensor`] trait module knows none).

use crate::{bno055, mpu6050, sensor::Model};

impl Model {
    /// The chip id register's value (BNO055 CHIP_ID 0x00, MPU-6050 WHO_AM_I 0x75).
    pub fn chip_id(self) -> u8 {
        match self {
            Model::Bno055 => bno055::CHIP_ID,
            Model::Mpu6050 => mpu6050::WHO_AM_I_VALUE,
        }
    }

    /// The 7-bit addresses the chip can strap to.
    pub fn addresses(self) -> &'static [u8] {
        match self {
            Model::Bno055 => bno055::ADDRESSES,
            Model::Mpu6050 => mpu6050::ADDRESSES,
        }
    }
}
