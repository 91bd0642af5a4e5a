//! One declarative control table per DYNAMIXEL model, and the registry of the models the
//! bridge and the emulator know. Everything either of them knows about a model comes from
//! its [`ModelTable`]: model number, config-file spelling, register addresses and sizes,
//! access, factory values, units and the ranges that are checked. `ADDING_A_SERVO.md`
//! next to this crate's `Cargo.toml` says how to add one.

mod xl330_m077;
mod xl330_m288;
mod xl430_w250;

/// One named register of the X series (Protocol 2.0). A model's table says where it is, if
/// the model has it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[allow(missing_docs)]
pub enum Reg {
    ModelNumber,
    ModelInformation,
    FirmwareVersion,
    Id,
    BaudRate,
    ReturnDelayTime,
    DriveMode,
    OperatingMode,
    SecondaryId,
    ProtocolType,
    HomingOffset,
    MovingThreshold,
    TemperatureLimit,
    MaxVoltageLimit,
    MinVoltageLimit,
    PwmLimit,
    CurrentLimit,
    VelocityLimit,
    MaxPositionLimit,
    MinPositionLimit,
    StartupConfiguration,
    PwmSlope,
    Shutdown,
    TorqueEnable,
    Led,
    StatusReturnLevel,
    RegisteredInstruction,
    HardwareErrorStatus,
    VelocityIGain,
    VelocityPGain,
    PositionDGain,
    PositionIGain,
    PositionPGain,
    Feedforward2ndGain,
    Feedforward1stGain,
    BusWatchdog,
    GoalPwm,
    GoalCurrent,
    GoalVelocity,
    ProfileAcceleration,
    ProfileVelocity,
    GoalPosition,
    RealtimeTick,
    Moving,
    MovingStatus,
    PresentPwm,
    /// Present Current (XL330: 1 mA).
    PresentCurrent,
    /// Present Load (XL430: 0.1 % of the maximum output), at the address XL330 has Present
    /// Current.
    PresentLoad,
    PresentVelocity,
    PresentPosition,
    VelocityTrajectory,
    PositionTrajectory,
    PresentInputVoltage,
    PresentTemperature,
    BackupReady,
}

/// Who may write a register.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// Read only.
    R,
    /// Read and write (EEPROM ones only with torque off).
    Rw,
}

/// One row of an e-Manual control table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Register {
    /// Which register.
    pub reg: Reg,
    /// Address.
    pub addr: u16,
    /// Size in bytes (1, 2 or 4; little-endian).
    pub size: u16,
    /// Access.
    pub access: Access,
    /// Initial (factory) value, where the e-Manual gives one.
    pub initial: Option<i64>,
    /// The e-Manual's Range column, where this software checks or uses it.
    pub range: Option<(i64, i64)>,
    /// Value of one raw unit in `unit` (e.g. 0.1 for 0.1 V), 1.0 where there is none.
    pub scale: f64,
    /// Unit after scaling ("V", "rev/min", "pulse", ...), empty where there is none.
    pub unit: &'static str,
}

/// A row: `reg` at `addr`, `size` bytes; refine with the builder methods.
pub const fn reg(reg: Reg, addr: u16, size: u16, access: Access) -> Register {
    Register {
        reg,
        addr,
        size,
        access,
        initial: None,
        range: None,
        scale: 1.0,
        unit: "",
    }
}

impl Register {
    /// With the factory value.
    pub const fn init(self, v: i64) -> Self {
        Self {
            initial: Some(v),
            ..self
        }
    }
    /// With the range this software checks.
    pub const fn range(self, lo: i64, hi: i64) -> Self {
        Self {
            range: Some((lo, hi)),
            ..self
        }
    }
    /// With one raw unit worth `scale` `unit`.
    pub const fn unit(self, scale: f64, unit: &'static str) -> Self {
        Self {
            scale,
            unit,
            ..self
        }
    }
    /// Address and size.
    pub fn field(&self) -> Field {
        Field {
            addr: self.addr,
            size: self.size,
        }
    }
}

/// Address and size of a register.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    /// Address.
    pub addr: u16,
    /// Size in bytes.
    pub size: u16,
}

/// Everything this software knows about one servo model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelTable {
    /// Config-file and command-line spelling, e.g. `xl330-m288`.
    pub name: &'static str,
    /// Other spellings accepted (case-insensitive), e.g. `xl330`, `xl330-m288-t`.
    pub aliases: &'static [&'static str],
    /// Product name, e.g. `XL330-M288-T`.
    pub product: &'static str,
    /// The Model Number (0) the servo reports (and answers a Ping with).
    pub model_number: u16,
    /// Where the figures come from.
    pub source: &'static str,
    /// Size of the control table in bytes (highest address + 1, Indirect Data included).
    pub table_size: u16,
    /// First RAM address: below it (EEPROM) is writable only with torque off.
    pub ram_start: u16,
    /// Encoder pulses per revolution.
    pub ticks_per_rev: u32,
    /// Recommended input voltage, 0.1 V (what the emulator reports).
    pub recommended_voltage: u16,
    /// The rows. Indirect Address/Data are not listed (nothing here uses them).
    pub registers: &'static [Register],
}

impl ModelTable {
    /// The row of `r`, if this model has it.
    pub fn get(&self, r: Reg) -> Option<&'static Register> {
        self.registers.iter().find(|x| x.reg == r)
    }
    /// Address and size of `r`, if this model has it.
    pub fn field(&self, r: Reg) -> Option<Field> {
        self.get(r).map(Register::field)
    }
    /// The Range of `r`, if the table gives one.
    pub fn range(&self, r: Reg) -> Option<(i64, i64)> {
        self.get(r).and_then(|x| x.range)
    }
}

/// The XL330-M288-T rows, for [`crate::control_table`]'s test addresses.
pub(crate) const fn xl330_m288_registers() -> &'static [Register] {
    xl330_m288::TABLE.registers
}

/// Defines [`Model`] from `Variant => TABLE` lines: the registry.
macro_rules! registry {
    ($($(#[$doc:meta])* $variant:ident => $table:path,)+) => {
        /// A servo model this software knows: one per table in the registry.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum Model {
            $($(#[$doc])* $variant,)+
        }

        impl Model {
            /// Every known model, in registry order.
            pub const ALL: &'static [Model] = &[$(Model::$variant,)+];

            /// The model's table.
            pub fn table(self) -> &'static ModelTable {
                match self {
                    $(Model::$variant => &$table,)+
                }
            }
        }
    };
}

// The registry: one line per model.
registry! {
    /// XL330-M288-T.
    Xl330M288 => xl330_m288::TABLE,
    /// XL330-M077-T.
    Xl330M077 => xl330_m077::TABLE,
    /// XL430-W250-T.
    Xl430W250 => xl430_w250::TABLE,
}

impl Model {
    /// The Model Number (0) the servo reports.
    pub fn model_number(self) -> u16 {
        self.table().model_number
    }
    /// The model reporting this Model Number, if known.
    pub fn from_model_number(n: u16) -> Option<Model> {
        Model::ALL.iter().copied().find(|m| m.model_number() == n)
    }
    /// Config-file / command-line name.
    pub fn name(self) -> &'static str {
        self.table().name
    }
    /// Parses a config name or alias, case-insensitive.
    pub fn parse(s: &str) -> Option<Model> {
        let s = s.to_ascii_lowercase();
        Model::ALL.iter().copied().find(|m| {
            let t = m.table();
            t.name == s || t.aliases.contains(&s.as_str())
        })
    }
    /// The config names of every known model, comma-separated (for messages).
    pub fn known() -> String {
        Model::ALL
            .iter()
            .map(|m| m.name())
            .collect::<Vec<_>>()
            .join(", ")
    }
    /// Size of the control table in bytes.
    pub fn table_size(self) -> usize {
        usize::from(self.table().table_size)
    }
    /// Highest Baud Rate (8) code the model takes.
    pub fn max_baud_code(self) -> u8 {
        self.table()
            .range(Reg::BaudRate)
            .and_then(|(_, hi)| u8::try_from(hi).ok())
            .unwrap_or(0)
    }
    /// Goal positions position control mode accepts (Min/Max Position Limit's range), ticks.
    pub fn position_range(self) -> (i32, i32) {
        self.table()
            .range(Reg::MaxPositionLimit)
            .and_then(|(lo, hi)| Some((i32::try_from(lo).ok()?, i32::try_from(hi).ok()?)))
            .unwrap_or((0, 0))
    }
}

impl std::fmt::Display for Model {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} (model number {})", self.name(), self.model_number())
    }
}

impl serde::Serialize for Model {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> serde::Deserialize<'de> for Model {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        Model::parse(&s).ok_or_else(|| {
            serde::de::Error::custom(format!("unknown model {s:?} (known: {})", Model::known()))
        })
    }
}

/// Addresses and sizes of the registers the servo bridge uses, resolved from one table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BridgeRegisters {
    /// Model Number.
    pub model_number: Field,
    /// Torque Enable.
    pub torque_enable: Field,
    /// Return Delay Time.
    pub return_delay_time: Field,
    /// Operating Mode.
    pub operating_mode: Field,
    /// Max Position Limit.
    pub max_position_limit: Field,
    /// Min Position Limit.
    pub min_position_limit: Field,
    /// Goal Position.
    pub goal_position: Field,
    /// Present Position.
    pub present_position: Field,
    /// Hardware Error Status.
    pub hardware_error_status: Field,
    /// Present Input Voltage.
    pub present_input_voltage: Field,
    /// Present Temperature.
    pub present_temperature: Field,
    /// Volts per raw unit of Present Input Voltage.
    pub volts_per_unit: f64,
}

impl BridgeRegisters {
    /// The bridge's registers in `t`, or the first one `t` lacks.
    pub fn of(t: &ModelTable) -> Result<Self, Reg> {
        let f = |r: Reg| t.field(r).ok_or(r);
        Ok(Self {
            model_number: f(Reg::ModelNumber)?,
            torque_enable: f(Reg::TorqueEnable)?,
            return_delay_time: f(Reg::ReturnDelayTime)?,
            operating_mode: f(Reg::OperatingMode)?,
            max_position_limit: f(Reg::MaxPositionLimit)?,
            min_position_limit: f(Reg::MinPositionLimit)?,
            goal_position: f(Reg::GoalPosition)?,
            present_position: f(Reg::PresentPosition)?,
            hardware_error_status: f(Reg::HardwareErrorStatus)?,
            present_input_voltage: f(Reg::PresentInputVoltage)?,
            present_temperature: f(Reg::PresentTemperature)?,
            volts_per_unit: t.get(Reg::PresentInputVoltage).map_or(0.1, |r| r.scale),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A table without a register the bridge drives is named as such, not half used.
    #[test]
    fn a_table_lacking_a_bridge_register_says_which() {
        let rows: Vec<Register> = xl330_m288::TABLE
            .registers
            .iter()
            .copied()
            .filter(|r| r.reg != Reg::GoalPosition)
            .collect();
        let t = ModelTable {
            registers: rows.leak(),
            ..xl330_m288::TABLE
        };
        assert_eq!(BridgeRegisters::of(&t), Err(Reg::GoalPosition));
        let full = BridgeRegisters::of(&xl330_m288::TABLE).unwrap();
        assert_eq!(full.goal_position, Field { addr: 116, size: 4 });
        assert_eq!(full.present_position, Field { addr: 132, size: 4 });
        assert_eq!(full.volts_per_unit, 0.1);
    }

    /// What every table must hold for the bridge and the emulator to drive the model.
    #[test]
    fn every_table_is_complete_and_consistent() {
        let mut numbers = std::collections::HashSet::new();
        let mut names = std::collections::HashSet::new();
        for &m in Model::ALL {
            let t = m.table();
            assert!(
                numbers.insert(t.model_number),
                "{}: model number twice",
                t.name
            );
            for n in std::iter::once(t.name).chain(t.aliases.iter().copied()) {
                assert!(names.insert(n), "{n} spelled by two models");
                assert_eq!(n, n.to_ascii_lowercase(), "spellings are lower case");
                assert_eq!(Model::parse(n), Some(m));
            }
            assert_eq!(Model::from_model_number(t.model_number), Some(m));
            assert_eq!(
                t.get(Reg::ModelNumber).and_then(|r| r.initial),
                Some(i64::from(t.model_number)),
                "{}: Model Number row and model_number agree",
                t.name
            );
            let bridge = BridgeRegisters::of(t);
            assert!(bridge.is_ok(), "{}: lacks {:?}", t.name, bridge.err());
            assert!(m.max_baud_code() > 0, "{}: Baud Rate range", t.name);
            let (lo, hi) = m.position_range();
            assert!(lo < hi, "{}: Max Position Limit range", t.name);
            assert!(hi < t.ticks_per_rev as i32);
            // Rows: sizes 1/2/4, in address order, not overlapping, inside the table.
            let mut end = 0;
            let mut seen = std::collections::HashSet::new();
            for r in t.registers {
                assert!(seen.insert(r.reg), "{}: {:?} twice", t.name, r.reg);
                assert!(matches!(r.size, 1 | 2 | 4), "{}: {:?} size", t.name, r.reg);
                assert!(
                    r.addr >= end,
                    "{}: {:?} overlaps or out of order",
                    t.name,
                    r.reg
                );
                end = r.addr + r.size;
                if let Some(v) = r.initial {
                    let bits = 8 * u32::from(r.size);
                    assert!(v >= -(1 << (bits - 1)) && v < (1 << bits), "{:?}", r.reg);
                }
            }
            assert!(end <= t.table_size, "{}: rows past table_size", t.name);
            assert!(t.ram_start == t.field(Reg::TorqueEnable).unwrap().addr);
        }
    }
}
