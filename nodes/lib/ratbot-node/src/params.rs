//! Typed parameter declarations with defaults, ranges and validation, plus change notification.
//!
//! Values live in ros2-client's parameter store, which serves the six `rcl_interfaces`
//! services (`ros2 param list/get/set/describe/dump`). This module plugs a validator
//! (type, range, read-only, custom check) and a set action (mirror + broadcast) into it.

use std::{
    collections::BTreeMap,
    sync::{
        Arc, Mutex,
        atomic::{AtomicBool, Ordering},
    },
};

use ros2_client::{NodeOptions, ParameterValue, parameters::ParameterType};
use tokio::sync::broadcast;

use crate::error::{NodeError, Result};

type CustomCheck = dyn Fn(&ParameterValue) -> std::result::Result<(), String> + Send + Sync;

/// Inclusive numeric bounds for a parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    /// Integer parameter bounds.
    Integer {
        /// Smallest allowed value.
        min: i64,
        /// Largest allowed value.
        max: i64,
    },
    /// Double parameter bounds.
    Double {
        /// Smallest allowed value.
        min: f64,
        /// Largest allowed value.
        max: f64,
    },
}

/// One parameter declaration: name, default (which fixes the type), and constraints.
pub struct ParamDecl {
    name: String,
    default: ParameterValue,
    description: String,
    range: Option<Range>,
    read_only: bool,
    check: Option<Box<CustomCheck>>,
}

impl ParamDecl {
    fn new(name: &str, default: ParameterValue) -> Self {
        Self {
            name: name.to_string(),
            default,
            description: String::new(),
            range: None,
            read_only: false,
            check: None,
        }
    }
    /// A double parameter.
    pub fn double(name: &str, default: f64) -> Self {
        Self::new(name, ParameterValue::Double(default))
    }
    /// An integer parameter.
    pub fn integer(name: &str, default: i64) -> Self {
        Self::new(name, ParameterValue::Integer(default))
    }
    /// A boolean parameter.
    pub fn boolean(name: &str, default: bool) -> Self {
        Self::new(name, ParameterValue::Boolean(default))
    }
    /// A string parameter.
    pub fn string(name: &str, default: &str) -> Self {
        Self::new(name, ParameterValue::String(default.to_string()))
    }
    /// A double-array parameter.
    pub fn double_array(name: &str, default: Vec<f64>) -> Self {
        Self::new(name, ParameterValue::DoubleArray(default))
    }
    /// Any parameter value.
    pub fn value(name: &str, default: ParameterValue) -> Self {
        Self::new(name, default)
    }
    /// Inclusive range for a double parameter (also applied to each element of a double array).
    pub fn range(mut self, min: f64, max: f64) -> Self {
        self.range = Some(Range::Double { min, max });
        self
    }
    /// Inclusive range for an integer parameter.
    pub fn int_range(mut self, min: i64, max: i64) -> Self {
        self.range = Some(Range::Integer { min, max });
        self
    }
    /// Human-readable description (kept for documentation; see crate docs on `describe`).
    pub fn description(mut self, text: &str) -> Self {
        self.description = text.to_string();
        self
    }
    /// Rejects every remote or local change after startup.
    pub fn read_only(mut self) -> Self {
        self.read_only = true;
        self
    }
    /// Extra check run after type and range checks; `Err(reason)` rejects the value.
    pub fn check(
        mut self,
        f: impl Fn(&ParameterValue) -> std::result::Result<(), String> + Send + Sync + 'static,
    ) -> Self {
        self.check = Some(Box::new(f));
        self
    }
    /// The parameter name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// The description given with [`ParamDecl::description`].
    pub fn description_text(&self) -> &str {
        &self.description
    }

    fn validate(&self, value: &ParameterValue, started: bool) -> std::result::Result<(), String> {
        let name = &self.name;
        if started && self.read_only {
            return Err(format!("parameter '{name}' is read-only"));
        }
        if value.to_parameter_type() != self.default.to_parameter_type() {
            return Err(format!(
                "parameter '{name}' has type {:?}, got {:?}",
                self.default.to_parameter_type(),
                value.to_parameter_type()
            ));
        }
        match (self.range, value) {
            (Some(Range::Double { min, max }), ParameterValue::Double(v)) => {
                check_f64(name, *v, min, max)?
            }
            (Some(Range::Double { min, max }), ParameterValue::DoubleArray(vs)) => {
                for v in vs {
                    check_f64(name, *v, min, max)?;
                }
            }
            (Some(Range::Integer { min, max }), ParameterValue::Integer(v))
                if *v < min || *v > max =>
            {
                return Err(format!(
                    "parameter '{name}' = {v} is outside [{min}, {max}]"
                ));
            }
            (Some(Range::Integer { min, max }), ParameterValue::IntegerArray(vs)) => {
                if let Some(v) = vs.iter().find(|v| **v < min || **v > max) {
                    return Err(format!(
                        "parameter '{name}' element {v} is outside [{min}, {max}]"
                    ));
                }
            }
            _ => {}
        }
        if let Some(check) = &self.check {
            check(value).map_err(|r| format!("parameter '{name}': {r}"))?;
        }
        Ok(())
    }
}

fn check_f64(name: &str, v: f64, min: f64, max: f64) -> std::result::Result<(), String> {
    if !v.is_finite() || v < min || v > max {
        return Err(format!(
            "parameter '{name}' = {v} is outside [{min}, {max}]"
        ));
    }
    Ok(())
}

/// A parameter that changed, as delivered to [`Params::subscribe`] receivers.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamChange {
    /// Parameter name.
    pub name: String,
    /// The new (already validated) value.
    pub value: ParameterValue,
}

struct Shared {
    decls: BTreeMap<String, ParamDecl>,
    values: Mutex<BTreeMap<String, ParameterValue>>,
    started: AtomicBool,
    tx: broadcast::Sender<ParamChange>,
}

/// Handle to a node's declared parameters: typed reads and change notifications. Cheap to clone.
#[derive(Clone)]
pub struct Params {
    shared: Arc<Shared>,
}

/// Capacity of the change broadcast; a receiver that lags further loses the oldest changes.
pub const CHANGE_CHANNEL_CAPACITY: usize = 64;

impl Params {
    /// Checks declarations (unique names, defaults valid) and builds the handle.
    pub fn new(decls: Vec<ParamDecl>) -> Result<Self> {
        let mut map = BTreeMap::new();
        let mut values = BTreeMap::new();
        for d in decls {
            if d.name == "use_sim_time" || d.name.is_empty() {
                return Err(NodeError::BadParameter {
                    name: d.name,
                    reason: "reserved or empty name".into(),
                });
            }
            if let Err(reason) = d.validate(&d.default, false) {
                return Err(NodeError::BadParameter {
                    name: d.name.clone(),
                    reason,
                });
            }
            values.insert(d.name.clone(), d.default.clone());
            let name = d.name.clone();
            if map.insert(name.clone(), d).is_some() {
                return Err(NodeError::BadParameter {
                    name,
                    reason: "declared twice".into(),
                });
            }
        }
        let (tx, _) = broadcast::channel(CHANGE_CHANNEL_CAPACITY);
        Ok(Self {
            shared: Arc::new(Shared {
                decls: map,
                values: Mutex::new(values),
                started: AtomicBool::new(false),
                tx,
            }),
        })
    }

    /// Adds the declarations, validator and set action to ros2-client node options.
    pub(crate) fn install(&self, mut opts: NodeOptions) -> NodeOptions {
        for d in self.shared.decls.values() {
            opts = opts.declare_parameter(&d.name, d.default.clone());
        }
        let v = Arc::clone(&self.shared);
        let a = Arc::clone(&self.shared);
        opts.parameter_validator(Box::new(move |name, value| {
            let started = v.started.load(Ordering::Acquire);
            match v.decls.get(name) {
                Some(d) => d.validate(value, started),
                None => Err(format!("parameter '{name}' is not declared")),
            }
        }))
        .parameter_set_action(Box::new(move |name, value| {
            if let Ok(mut vals) = a.values.lock() {
                vals.insert(name.to_string(), value.clone());
            }
            if a.started.load(Ordering::Acquire) {
                // No receivers is fine: nobody is listening for changes.
                let _ = a.tx.send(ParamChange {
                    name: name.to_string(),
                    value: value.clone(),
                });
            }
            Ok(())
        }))
    }

    /// Marks startup done: from now on changes are broadcast and read-only is enforced.
    pub(crate) fn start(&self) {
        self.shared.started.store(true, Ordering::Release);
    }

    /// A receiver of every accepted change from now on (remote `ros2 param set` or local set).
    pub fn subscribe(&self) -> broadcast::Receiver<ParamChange> {
        self.shared.tx.subscribe()
    }

    /// Current value of a declared parameter.
    pub fn get(&self, name: &str) -> Option<ParameterValue> {
        self.shared.values.lock().ok()?.get(name).cloned()
    }
    /// Current value of a double parameter.
    pub fn get_f64(&self, name: &str) -> Option<f64> {
        match self.get(name)? {
            ParameterValue::Double(v) => Some(v),
            _ => None,
        }
    }
    /// Current value of an integer parameter.
    pub fn get_i64(&self, name: &str) -> Option<i64> {
        match self.get(name)? {
            ParameterValue::Integer(v) => Some(v),
            _ => None,
        }
    }
    /// Current value of a boolean parameter.
    pub fn get_bool(&self, name: &str) -> Option<bool> {
        match self.get(name)? {
            ParameterValue::Boolean(v) => Some(v),
            _ => None,
        }
    }
    /// Current value of a string parameter.
    pub fn get_string(&self, name: &str) -> Option<String> {
        match self.get(name)? {
            ParameterValue::String(v) => Some(v),
            _ => None,
        }
    }
    /// Declared type of a parameter.
    pub fn param_type(&self, name: &str) -> Option<ParameterType> {
        self.shared
            .decls
            .get(name)
            .map(|d| d.default.to_parameter_type())
    }
    /// Names of the declared parameters.
    pub fn names(&self) -> Vec<String> {
        self.shared.decls.keys().cloned().collect()
    }
    /// Runs the validator as a remote set would (for unit tests and local pre-checks).
    pub fn validate(&self, name: &str, value: &ParameterValue) -> std::result::Result<(), String> {
        match self.shared.decls.get(name) {
            Some(d) => d.validate(value, self.shared.started.load(Ordering::Acquire)),
            None => Err(format!("parameter '{name}' is not declared")),
        }
    }
}

/// Keeps parameters in step with state a node changes itself (a command sets what a
/// parameter also sets), at most once per interval: under a flood of changing commands
/// the node sets each parameter, and publishes `/parameter_events`, at most 10 times a
/// second (the latest value), instead of once per command.
#[derive(Debug)]
pub struct ParamMirror {
    interval: std::time::Duration,
    last: Option<std::time::Instant>,
    pending: BTreeMap<String, ParameterValue>,
    sent: BTreeMap<String, ParameterValue>,
}

impl Default for ParamMirror {
    fn default() -> Self {
        Self::new(std::time::Duration::from_millis(100))
    }
}

impl ParamMirror {
    /// At most one update per parameter per `interval`.
    pub fn new(interval: std::time::Duration) -> Self {
        Self {
            interval,
            last: None,
            pending: BTreeMap::new(),
            sent: BTreeMap::new(),
        }
    }
    /// `name` should become `value` (replacing a value still pending).
    pub fn set(&mut self, name: &str, value: ParameterValue) {
        self.pending.insert(name.to_string(), value);
    }
    /// Whether an update is waiting.
    pub fn is_pending(&self) -> bool {
        !self.pending.is_empty()
    }
    /// Sets what is pending if the interval has passed since the last update.
    pub fn flush_due(&mut self, node: &crate::RatNode) {
        if self.pending.is_empty() || self.last.is_some_and(|t| t.elapsed() < self.interval) {
            return;
        }
        self.last = Some(std::time::Instant::now());
        for (name, value) in std::mem::take(&mut self.pending) {
            match node.set_param(&name, value.clone()) {
                Ok(()) => {
                    self.sent.insert(name, value);
                }
                Err(e) => tracing::warn!("parameter {name} not updated: {e}"),
            }
        }
    }
    /// Whether a change notification is this mirror's own last update coming back (the
    /// state already moved on, or already is that value): the node should ignore it.
    pub fn is_echo(&self, change: &ParamChange) -> bool {
        self.sent.get(&change.name) == Some(&change.value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation() {
        let p = Params::new(vec![
            ParamDecl::double("gain", 1.0).range(0.0, 10.0),
            ParamDecl::integer("n", 3).int_range(1, 5),
            ParamDecl::string("mode", "walk").check(|v| match v {
                ParameterValue::String(s) if s == "walk" || s == "trot" => Ok(()),
                _ => Err("must be walk or trot".into()),
            }),
            ParamDecl::boolean("fixed", true).read_only(),
        ])
        .unwrap();
        assert!(p.validate("gain", &ParameterValue::Double(5.0)).is_ok());
        let e = p
            .validate("gain", &ParameterValue::Double(11.0))
            .unwrap_err();
        assert!(e.contains("outside [0, 10]"), "{e}");
        assert!(
            p.validate("gain", &ParameterValue::Double(f64::NAN))
                .is_err()
        );
        assert!(p.validate("gain", &ParameterValue::Integer(5)).is_err());
        assert!(p.validate("n", &ParameterValue::Integer(6)).is_err());
        assert!(
            p.validate("mode", &ParameterValue::String("run".into()))
                .is_err()
        );
        assert!(p.validate("fixed", &ParameterValue::Boolean(false)).is_ok());
        p.start();
        assert!(
            p.validate("fixed", &ParameterValue::Boolean(false))
                .is_err()
        );
        assert!(p.validate("nope", &ParameterValue::Boolean(false)).is_err());
        assert_eq!(p.get_f64("gain"), Some(1.0));
    }

    #[test]
    fn bad_declarations() {
        assert!(Params::new(vec![ParamDecl::double("g", 20.0).range(0.0, 10.0)]).is_err());
        assert!(
            Params::new(vec![
                ParamDecl::double("g", 1.0),
                ParamDecl::double("g", 2.0)
            ])
            .is_err()
        );
        assert!(Params::new(vec![ParamDecl::boolean("use_sim_time", true)]).is_err());
    }
}
