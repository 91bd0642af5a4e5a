//! XL330-M077-T. Figures: ROBOTIS e-Manual, XL330-M077-T control table
//! (<https://emanual.robotis.com/docs/en/dxl/x/xl330-m077/>), EEPROM and RAM areas: address,
//! size, access, initial value, range and unit as printed there.

use super::{Access::*, ModelTable, Reg::*, Register, reg};

/// The XL330-M077-T.
pub const TABLE: ModelTable = ModelTable {
    name: "xl330-m077",
    aliases: &["xl330-m077-t"],
    product: "XL330-M077-T",
    model_number: 1190,
    source: "https://emanual.robotis.com/docs/en/dxl/x/xl330-m077/",
    // Indirect Data 20 at 227.
    table_size: 228,
    ram_start: 64,
    // Resolution 4096 [pulse/rev].
    ticks_per_rev: 4096,
    // Input Voltage 3.7 ~ 6.0 V (Recommended: 5.0 V).
    recommended_voltage: 50,
    registers: REGISTERS,
};

const REGISTERS: &[Register] = &[
    // EEPROM
    reg(ModelNumber, 0, 2, R).init(1190),
    reg(ModelInformation, 2, 4, R),
    reg(FirmwareVersion, 6, 1, R),
    reg(Id, 7, 1, Rw).init(1).range(0, 252),
    reg(BaudRate, 8, 1, Rw).init(1).range(0, 6),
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
    reg(TemperatureLimit, 31, 1, Rw).init(70).unit(1.0, "degC"),
    reg(MaxVoltageLimit, 32, 2, Rw).init(70).unit(0.1, "V"),
    reg(MinVoltageLimit, 34, 2, Rw).init(35).unit(0.1, "V"),
    reg(PwmLimit, 36, 2, Rw).init(885).unit(0.113, "%"),
    reg(CurrentLimit, 38, 2, Rw).init(1750).unit(1.0, "mA"),
    reg(VelocityLimit, 44, 4, Rw)
        .init(1620)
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
    reg(PwmSlope, 62, 1, Rw).init(140).unit(1.977, "mV/ms"),
    reg(Shutdown, 63, 1, Rw).init(53),
    // RAM
    reg(TorqueEnable, 64, 1, Rw).init(0),
    reg(Led, 65, 1, Rw).init(0),
    reg(StatusReturnLevel, 68, 1, Rw).init(2),
    reg(RegisteredInstruction, 69, 1, R).init(0),
    reg(HardwareErrorStatus, 70, 1, R).init(0),
    reg(VelocityIGain, 76, 2, Rw).init(400),
    reg(VelocityPGain, 78, 2, Rw).init(40),
    reg(PositionDGain, 80, 2, Rw).init(0),
    reg(PositionIGain, 82, 2, Rw).init(400),
    reg(PositionPGain, 84, 2, Rw).init(400),
    reg(Feedforward2ndGain, 88, 2, Rw).init(0),
    reg(Feedforward1stGain, 90, 2, Rw).init(0),
    reg(BusWatchdog, 98, 1, Rw).init(0).unit(20.0, "ms"),
    reg(GoalPwm, 100, 2, Rw).unit(0.113, "%"),
    reg(GoalCurrent, 102, 2, Rw).unit(1.0, "mA"),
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
    reg(PresentCurrent, 126, 2, R).unit(1.0, "mA"),
    reg(PresentVelocity, 128, 4, R).unit(0.229, "rev/min"),
    reg(PresentPosition, 132, 4, R).unit(1.0, "pulse"),
    reg(VelocityTrajectory, 136, 4, R).unit(0.229, "rev/min"),
    reg(PositionTrajectory, 140, 4, R).unit(1.0, "pulse"),
    reg(PresentInputVoltage, 144, 2, R).unit(0.1, "V"),
    reg(PresentTemperature, 146, 1, R).unit(1.0, "degC"),
    reg(BackupReady, 147, 1, R),
];
