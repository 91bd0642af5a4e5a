//! DYNAMIXEL Protocol 2.0 facts shared by every model: instruction codes, status errors,
//! ids, the X-series Baud Rate codes and Hardware Error Status bits. What differs per
//! model (addresses, sizes, factory values, ranges, units) is in [`crate::models`].

use crate::models::{Reg, Register, xl330_m288_registers};

/// Model Number (0), 2 bytes: where every Protocol 2.0 servo says what it is (a Ping
/// answers it too), so it is read before the model, and its table, is known.
pub const MODEL_NUMBER: u16 = 0;

const fn addr_in(regs: &[Register], r: Reg) -> u16 {
    let mut i = 0;
    while i < regs.len() {
        if regs[i].reg as u8 == r as u8 {
            return regs[i].addr;
        }
        i += 1;
    }
    panic!("register not in the table")
}

/// Addresses in the XL330-M288-T table, for tests and tools that talk to that model (the
/// bridge and the emulator look every address up in the model's own table).
pub mod xl330 {
    use super::*;
    const T: &[Register] = xl330_m288_registers();
    /// Torque Enable.
    pub const TORQUE_ENABLE: u16 = addr_in(T, Reg::TorqueEnable);
    /// Return Delay Time.
    pub const RETURN_DELAY_TIME: u16 = addr_in(T, Reg::ReturnDelayTime);
    /// Operating Mode.
    pub const OPERATING_MODE: u16 = addr_in(T, Reg::OperatingMode);
    /// Hardware Error Status.
    pub const HARDWARE_ERROR_STATUS: u16 = addr_in(T, Reg::HardwareErrorStatus);
    /// Goal Position.
    pub const GOAL_POSITION: u16 = addr_in(T, Reg::GoalPosition);
    /// Present Position.
    pub const PRESENT_POSITION: u16 = addr_in(T, Reg::PresentPosition);
}
pub use xl330::*;

/// Operating Mode value for position control (0..360 deg, limits apply).
pub const OPERATING_MODE_POSITION: u8 = 3;
/// Protocol 2.0 instruction codes.
pub mod instruction {
    /// Ping.
    pub const PING: u8 = 0x01;
    /// Read.
    pub const READ: u8 = 0x02;
    /// Write.
    pub const WRITE: u8 = 0x03;
    /// Reg Write.
    pub const REG_WRITE: u8 = 0x04;
    /// Action.
    pub const ACTION: u8 = 0x05;
    /// Factory Reset.
    pub const FACTORY_RESET: u8 = 0x06;
    /// Reboot.
    pub const REBOOT: u8 = 0x08;
    /// Clear.
    pub const CLEAR: u8 = 0x10;
    /// Status (return) packet.
    pub const STATUS: u8 = 0x55;
    /// Sync Read.
    pub const SYNC_READ: u8 = 0x82;
    /// Sync Write.
    pub const SYNC_WRITE: u8 = 0x83;
    /// Fast Sync Read (one status packet from the broadcast id for all devices).
    pub const FAST_SYNC_READ: u8 = 0x8A;
    /// Bulk Read.
    pub const BULK_READ: u8 = 0x92;
    /// Bulk Write.
    pub const BULK_WRITE: u8 = 0x93;
}

/// Protocol 2.0 status packet error numbers (bits 0-6 of the error byte; bit 7 is Alert).
pub mod status_error {
    /// Result Fail.
    pub const RESULT_FAIL: u8 = 0x01;
    /// Instruction Error (undefined instruction, or Action without Reg Write).
    pub const INSTRUCTION: u8 = 0x02;
    /// CRC Error.
    pub const CRC: u8 = 0x03;
    /// Data Range Error.
    pub const DATA_RANGE: u8 = 0x04;
    /// Data Length Error.
    pub const DATA_LENGTH: u8 = 0x05;
    /// Data Limit Error (value out of the field's range).
    pub const DATA_LIMIT: u8 = 0x06;
    /// Access Error (read-only field, EEPROM with torque on, undefined address).
    pub const ACCESS: u8 = 0x07;
    /// Alert bit: a hardware error is latched in Hardware Error Status (70).
    pub const ALERT: u8 = 0x80;
}

/// Broadcast id.
pub const BROADCAST_ID: u8 = 0xFE;
/// Highest unicast id.
pub const MAX_ID: u8 = 252;

/// Baud Rate (8) code for a bit rate (X series table: 0 = 9600 ... 7 = 4.5 M).
pub fn baud_code(bps: u32) -> Option<u8> {
    BAUD_TABLE.iter().position(|&b| b == bps).map(|i| i as u8)
}

/// Bit rate for a Baud Rate (8) code.
pub fn baud_of_code(code: u8) -> Option<u32> {
    BAUD_TABLE.get(usize::from(code)).copied()
}

const BAUD_TABLE: [u32; 8] = [
    9_600, 57_600, 115_200, 1_000_000, 2_000_000, 3_000_000, 4_000_000, 4_500_000,
];

/// Hardware Error Status (70) bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct HardwareError(pub u8);

impl HardwareError {
    /// Bit 0: input voltage out of the Min/Max Voltage Limit range.
    pub const INPUT_VOLTAGE: u8 = 0x01;
    /// Bit 2: internal temperature above Temperature Limit.
    pub const OVERHEATING: u8 = 0x04;
    /// Bit 3: motor encoder malfunction.
    pub const MOTOR_ENCODER: u8 = 0x08;
    /// Bit 4: electrical shock on the circuit or insufficient power.
    pub const ELECTRICAL_SHOCK: u8 = 0x10;
    /// Bit 5: persistent load beyond the maximum output.
    pub const OVERLOAD: u8 = 0x20;

    /// Whether no bit is set.
    pub fn is_ok(self) -> bool {
        self.0 == 0
    }
    /// Names of the set bits, for diagnostics.
    pub fn names(self) -> Vec<&'static str> {
        [
            (Self::INPUT_VOLTAGE, "input voltage"),
            (Self::OVERHEATING, "overheating"),
            (Self::MOTOR_ENCODER, "motor encoder"),
            (Self::ELECTRICAL_SHOCK, "electrical shock"),
            (Self::OVERLOAD, "overload"),
        ]
        .into_iter()
        .filter(|(bit, _)| self.0 & bit != 0)
        .map(|(_, n)| n)
        .collect()
    }
}

impl std::fmt::Display for HardwareError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.is_ok() {
            write!(f, "none")
        } else {
            write!(f, "0x{:02X} ({})", self.0, self.names().join(", "))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn baud_codes() {
        assert_eq!(baud_code(57_600), Some(1));
        assert_eq!(baud_code(1_000_000), Some(3));
        assert_eq!(baud_code(4_000_000), Some(6));
        assert_eq!(baud_code(250_000), None);
        assert_eq!(baud_of_code(7), Some(4_500_000));
        assert_eq!(baud_of_code(8), None);
    }

    #[test]
    fn hardware_error_names() {
        let e = HardwareError(HardwareError::OVERHEATING | HardwareError::OVERLOAD);
        assert_eq!(e.names(), vec!["overheating", "overload"]);
        assert_eq!(e.to_string(), "0x24 (overheating, overload)");
        assert!(HardwareError(0).is_ok());
    }
}
