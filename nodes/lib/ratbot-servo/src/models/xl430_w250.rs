//! XL430-W250-T. Figures: ROBOTIS e-Manual, XL430-W250-T control table
//! (<https://emanual.robotis.com/docs/en/dxl/x/xl430-w250/>), EEPROM and RAM areas: address,
//! size, access, initial value, range and unit as printed there. Unlike the XL330 it has no
//! Current Limit (38), PWM Slope (62) or Goal Current (102), has Present Load (0.1 %) where
//! the XL330 has Present Current, takes Baud Rate code 7 (4.5 Mbit/s), and 28 + 28 Indirect
//! Address/Data (Indirect Data 56 at 661).

use super::{Access::*, ModelTable, Reg::*, Register, reg};

/// The XL430-W250-T.
pub const TABLE: ModelTable = ModelTable {
    name: "xl430-w250",
    aliases: &["xl430", "xl430-w250-t"],
    product: "XL430-W250-T",
    model_number: 1060,
    source: "https://emanual.robotis.com/docs/en/dxl/x/xl430-w250/",
    // Indirect Data 56 at 661.
    table_size: 662,
    ram_start: 64,
    // Max/Min Position Limit 0 ~ 4,095 [pulse] over one turn: 4096 [pulse/rev].
    ticks_per_rev: 4096,
    // Input Voltage 6.5 ~ 12.0 V (Recommended: 11.1 V), the e-Manual's XL430-W250 figure.
    recommended_voltage: 111,
    registers: REGISTERS,
};

const REGISTERS: &[Register] = &[
    // EEPROM
    reg(ModelNumber, 0, 2, R).init(1060),
    reg(ModelInformation, 2, 4, R),
    reg(FirmwareVersion, 6, 1, R),
    reg(Id, 7, 1, Rw).init(1).range(0, 252),
    reg(BaudRate, 8, 1, Rw).init(1).range(0, 7),
    reg(ReturnDelayTime, 9, 1, Rw)
        .init(250)
        .range(0, 254)
        .unit(2.0, "us"),
    reg(DriveMode, 10, 1, Rw).init(0),
    reg(OperatingMode, 11, 1, Rw).init(3),
    reg(SecondaryId, 12, 1, Rw).init(255),
    reg(ProtocolType, 13, 1, Rw).init(2),
    reg(HomingOffset, 20, 4, Rw).init(0).unit(1.0, "pulse"),
    reg(MovingThreshold, 24, 4, Rw)
        .init(10)
        .unit(0.229, "rev/min"),
    reg(TemperatureLimit, 31, 1, Rw).init(72).unit(1.0, "degC"),
    reg(MaxVoltageLimit, 32, 2, Rw).init(140).unit(0.1, "V"),
    reg(MinVoltageLimit, 34, 2, Rw).init(60).unit(0.1, "V"),
    reg(PwmLimit, 36, 2, Rw).init(885).unit(0.113, "%"),
    reg(VelocityLimit, 44, 4, Rw)
        .init(265)
        .unit(0.229, "rev/min"),
    reg(MaxPositionLimit, 48, 4, Rw)
        .init(4095)
        .range(0, 4095)
        .unit(1.0, "pulse"),
    reg(MinPositionLimit, 52, 4, Rw)
        .init(0)
        .range(0, 4095)
        .unit(1.0, "pulse"),
    reg(StartupConfiguration, 60, 1, Rw).init(0),
    reg(Shutdown, 63, 1, Rw).init(52),
    // RAM
    reg(TorqueEnable, 64, 1, Rw).init(0),
    reg(Led, 65, 1, Rw).init(0),
    reg(StatusReturnLevel, 68, 1, Rw).init(2),
    reg(RegisteredInstruction, 69, 1, R).init(0),
    reg(HardwareErrorStatus, 70, 1, R).init(0),
    reg(VelocityIGain, 76, 2, Rw).init(1000),
    reg(VelocityPGain, 78, 2, Rw).init(100),
    reg(PositionDGain, 80, 2, Rw).init(4000),
    reg(PositionIGain, 82, 2, Rw).init(0),
    reg(PositionPGain, 84, 2, Rw).init(640),
    reg(Feedforward2ndGain, 88, 2, Rw).init(0),
    reg(Feedforward1stGain, 90, 2, Rw).init(0),
    reg(BusWatchdog, 98, 1, Rw).init(0).unit(20.0, "ms"),
    reg(GoalPwm, 100, 2, Rw).unit(0.113, "%"),
    reg(GoalVelocity, 104, 4, Rw).unit(0.229, "rev/min"),
    reg(ProfileAcceleration, 108, 4, Rw).init(0),
    reg(ProfileVelocity, 112, 4, Rw)
        .init(0)
        .unit(0.229, "rev/min"),
    reg(GoalPosition, 116, 4, Rw).unit(1.0, "pulse"),
    reg(RealtimeTick, 120, 2, R).unit(1.0, "ms"),
    reg(Moving, 122, 1, R).init(0),
    reg(MovingStatus, 123, 1, R).init(0),
    reg(PresentPwm, 124, 2, R),
    reg(PresentLoad, 126, 2, R).unit(0.1, "%"),
    reg(PresentVelocity, 128, 4, R).unit(0.229, "rev/min"),
    reg(PresentPosition, 132, 4, R).unit(1.0, "pulse"),
    reg(VelocityTrajectory, 136, 4, R).unit(0.229, "rev/min"),
    reg(PositionTrajectory, 140, 4, R).unit(1.0, "pulse"),
    reg(PresentInputVoltage, 144, 2, R).unit(0.1, "V"),
    reg(PresentTemperature, 146, 1, R).unit(1.0, "degC"),
    reg(BackupReady, 147, 1, R),
];

#[cfg(test)]
mod tests {
    use crate::{Model, ServoMap};

    #[test]
    fn a_servo_map_takes_it_at_its_own_baud_rates() {
        let map = |model: &str, baud: u32| {
            ServoMap::parse(&format!(
                "[bus]\nport = \"/dev/null\"\nbaud = {baud}\n[[joint]]\nname = \"a\"\nid = 1\nmodel = \"{model}\"\nmin_rad = -1.0\nmax_rad = 1.0\n[[joint]]\nname = \"b\"\nid = 2\nmodel = \"xl330\"\nmin_rad = -1.0\nmax_rad = 1.0\n"
            ))
        };
        // With an XL330 on the same bus (same layout), at 1 Mbit/s.
        let m = map("xl430", 1_000_000).unwrap();
        assert_eq!(m.joints[0].model, Model::Xl430W250);
        assert_eq!(m.joints[0].tick_limits(), (2048 - 652, 2048 + 652));
        // 4.5 Mbit/s (code 7) is an XL430 rate, not an XL330 one.
        let e = map("xl430-w250", 4_500_000).unwrap_err().to_string();
        assert!(e.contains("joint b: xl330-m288 does not support"), "{e}");
        assert_eq!(Model::Xl430W250.max_baud_code(), 7);
        assert_eq!(Model::parse("XL430-W250-T"), Some(Model::Xl430W250));
    }
}
