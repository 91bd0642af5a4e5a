//! The bridge's decisions as pure functions of (state, inputs, time): merge `/joint_commands`
//! by joint name, clamp to limits, limit the step per cycle, command watchdog, e-stop.
//!
//! Time is a `Duration` since an arbitrary origin handed in by the caller, so tests and
//! replays drive it without a clock.

use std::time::Duration;

use crate::map::ServoMap;

/// What the watchdog does when commands stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WatchdogAction {
    /// Keep torque on and hold the last goal.
    Hold,
    /// Turn torque off (the robot goes limp).
    TorqueOff,
}

impl std::str::FromStr for WatchdogAction {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "hold" => Ok(Self::Hold),
            "torque_off" | "torque-off" => Ok(Self::TorqueOff),
            _ => Err(format!(
                "watchdog action {s:?}: expected hold or torque_off"
            )),
        }
    }
}

/// Controller settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlConfig {
    /// Control loop rate, Hz.
    pub rate_hz: f64,
    /// Fastest a goal may move, rad/s (the per-cycle step is this over `rate_hz`).
    pub max_velocity: f64,
    /// No command for this long trips the watchdog.
    pub watchdog_timeout: Duration,
    /// What a tripped watchdog does.
    pub watchdog_action: WatchdogAction,
}

impl Default for ControlConfig {
    fn default() -> Self {
        Self {
            rate_hz: 200.0,
            max_velocity: 4.0,
            watchdog_timeout: Duration::from_millis(250),
            watchdog_action: WatchdogAction::Hold,
        }
    }
}

impl ControlConfig {
    /// Largest goal change per cycle, rad.
    pub fn max_step(&self) -> f64 {
        self.max_velocity / self.rate_hz
    }
}

/// What one `/joint_commands` message did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CommandReport {
    /// Joints whose target was set.
    pub accepted: usize,
    /// Joints whose target was clamped to a limit.
    pub clamped: Vec<String>,
    /// Names not in the servo map.
    pub unknown: Vec<String>,
    /// Why the whole message was dropped, if it was.
    pub rejected: Option<String>,
}

/// Watchdog state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Watchdog {
    /// Commands are fresh.
    Ok,
    /// No command for longer than the timeout.
    Tripped,
}

/// What the hardware should do this cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct StepOutput {
    /// Torque wanted on (all servos).
    pub torque: bool,
    /// Goal per joint (map order); `None` = nothing to send for that joint.
    pub goals: Vec<Option<f64>>,
    /// Watchdog state after this step.
    pub watchdog: Watchdog,
}

/// The bridge's control state.
#[derive(Debug, Clone)]
pub struct Controller {
    cfg: ControlConfig,
    names: Vec<String>,
    limits: Vec<(f64, f64)>,
    target: Vec<Option<f64>>,
    goal: Vec<Option<f64>>,
    commanded_at: Vec<Option<Duration>>,
    /// Origin of the watchdog before any command: torque goes on at start.
    started_at: Duration,
    last_command: Option<Duration>,
    estop: bool,
    /// A fresh command since the last torque-off (estop release or watchdog torque-off).
    rearm: bool,
    torque: bool,
}

impl Controller {
    /// A controller for the joints of `map`, started at `now`: torque on, holding.
    pub fn new(map: &ServoMap, cfg: ControlConfig, now: Duration) -> Self {
        let n = map.joints.len();
        Self {
            cfg,
            names: map.joints.iter().map(|j| j.name.clone()).collect(),
            limits: map.joints.iter().map(|j| (j.min_rad, j.max_rad)).collect(),
            target: vec![None; n],
            goal: vec![None; n],
            commanded_at: vec![None; n],
            started_at: now,
            last_command: None,
            estop: false,
            rearm: true,
            torque: false,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &ControlConfig {
        &self.cfg
    }

    /// Merges one command message: each named joint takes the new target, others keep theirs.
    pub fn on_command(
        &mut self,
        now: Duration,
        names: &[String],
        positions: &[f64],
    ) -> CommandReport {
        let mut r = CommandReport::default();
        if names.len() != positions.len() {
            r.rejected = Some(format!(
                "{} names but {} positions",
                names.len(),
                positions.len()
            ));
            return r;
        }
        if let Some(bad) = names.iter().zip(positions).find(|(_, p)| !p.is_finite()) {
            r.rejected = Some(format!("non-finite position for {}", bad.0));
            return r;
        }
        for (name, &p) in names.iter().zip(positions) {
            let Some(i) = self.names.iter().position(|n| n == name) else {
                r.unknown.push(name.clone());
                continue;
            };
            let (lo, hi) = self.limits[i];
            let c = p.clamp(lo, hi);
            if c != p {
                r.clamped.push(name.clone());
            }
            self.target[i] = Some(c);
            self.commanded_at[i] = Some(now);
            r.accepted += 1;
        }
        if r.accepted > 0 {
            self.last_command = Some(now);
            if !self.estop {
                self.rearm = true;
            }
        }
        r
    }

    /// E-stop: `true` turns torque off now and latches; `false` releases the latch, and
    /// torque comes back with the next command.
    pub fn on_estop(&mut self, engaged: bool) {
        if engaged {
            self.estop = true;
            self.rearm = false;
            self.torque = false;
        } else if self.estop {
            self.estop = false;
            self.rearm = false;
        }
    }

    /// Whether the e-stop latch is set.
    pub fn estopped(&self) -> bool {
        self.estop
    }

    /// Forgets goals after a (re)connect: the next torque-on starts from present positions.
    pub fn reset_hardware(&mut self) {
        self.goal.iter_mut().for_each(|g| *g = None);
        self.torque = false;
    }

    /// Forgets one joint's goal (its servo left the bus or came back): its next goal starts
    /// from the position read then, so a returning servo never jumps to a stale goal.
    pub fn reset_joint(&mut self, i: usize) {
        if let Some(g) = self.goal.get_mut(i) {
            *g = None;
        }
    }

    /// Whether commands are older than the watchdog timeout.
    pub fn watchdog(&self, now: Duration) -> Watchdog {
        let since = self.last_command.unwrap_or(self.started_at);
        if now.saturating_sub(since) > self.cfg.watchdog_timeout {
            Watchdog::Tripped
        } else {
            Watchdog::Ok
        }
    }

    /// One control cycle: `present` are the positions just read (map order, `None` = unknown).
    pub fn step(&mut self, now: Duration, present: &[Option<f64>]) -> StepOutput {
        let wd = self.watchdog(now);
        let max_step = self.cfg.max_step();
        let want_torque = !self.estop
            && self.rearm
            && !(wd == Watchdog::Tripped && self.cfg.watchdog_action == WatchdogAction::TorqueOff);
        if wd == Watchdog::Tripped && self.cfg.watchdog_action == WatchdogAction::TorqueOff {
            // Needs a fresh command to come back, not just the next cycle.
            self.rearm = false;
        }
        let turning_on = want_torque && !self.torque;
        self.torque = want_torque;
        let mut goals = vec![None; self.names.len()];
        for (i, goal_out) in goals.iter_mut().enumerate() {
            let p = present.get(i).copied().flatten();
            if !want_torque {
                // Limp: follow the measured position so re-enabling does not jump.
                self.goal[i] = p;
                self.target[i] = None;
                continue;
            }
            if turning_on || self.goal[i].is_none() {
                self.goal[i] = p;
            }
            // A joint whose own commands stopped holds where its goal is now.
            let stale = self.commanded_at[i]
                .is_none_or(|t| now.saturating_sub(t) > self.cfg.watchdog_timeout);
            if stale {
                self.target[i] = None;
            }
            let Some(g) = self.goal[i] else { continue };
            let desired = self.target[i].unwrap_or(g);
            let (lo, hi) = self.limits[i];
            let next = (g + (desired - g).clamp(-max_step, max_step)).clamp(lo, hi);
            self.goal[i] = Some(next);
            *goal_out = Some(next);
        }
        StepOutput {
            torque: want_torque,
            goals,
            watchdog: wd,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MAP: &str = r#"
[bus]
port = "/dev/null"
[[joint]]
name = "a"
id = 1
model = "xl330"
min_rad = -1.0
max_rad = 1.0
[[joint]]
name = "spine"
id = 9
model = "xl330"
min_rad = -0.5
max_rad = 0.5
"#;

    fn ms(v: u64) -> Duration {
        Duration::from_millis(v)
    }
    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }
    fn ctl(action: WatchdogAction) -> Controller {
        let map = ServoMap::parse(MAP).unwrap();
        let cfg = ControlConfig {
            rate_hz: 100.0,
            max_velocity: 10.0, // 0.1 rad per cycle
            watchdog_timeout: ms(250),
            watchdog_action: action,
        };
        Controller::new(&map, cfg, ms(0))
    }
    fn close(a: Option<f64>, b: f64) -> bool {
        a.is_some_and(|a| (a - b).abs() < 1e-9)
    }

    #[test]
    fn starts_holding_present_position() {
        let mut c = ctl(WatchdogAction::Hold);
        let o = c.step(ms(10), &[Some(0.3), Some(-0.2)]);
        assert!(o.torque);
        assert!(close(o.goals[0], 0.3) && close(o.goals[1], -0.2));
    }

    #[test]
    fn merges_by_name_clamps_and_limits_steps() {
        let mut c = ctl(WatchdogAction::Hold);
        c.step(ms(0), &[Some(0.0), Some(0.0)]);
        let r = c.on_command(ms(5), &names(&["a", "bogus"]), &[0.25, 1.0]);
        assert_eq!((r.accepted, r.unknown.clone()), (1, names(&["bogus"])));
        let r = c.on_command(ms(6), &names(&["spine"]), &[2.0]);
        assert_eq!(r.clamped, names(&["spine"]));
        let o = c.step(ms(10), &[Some(0.0), Some(0.0)]);
        assert!(close(o.goals[0], 0.1) && close(o.goals[1], 0.1));
        let o = c.step(ms(20), &[None, None]);
        assert!(close(o.goals[0], 0.2) && close(o.goals[1], 0.2));
        let o = c.step(ms(30), &[None, None]);
        assert!(close(o.goals[0], 0.25) && close(o.goals[1], 0.3));
        for t in 4..10 {
            c.step(ms(t * 10), &[None, None]);
        }
        let o = c.step(ms(100), &[None, None]);
        assert!(close(o.goals[1], 0.5), "{o:?}");
    }

    #[test]
    fn rejects_malformed_messages() {
        let mut c = ctl(WatchdogAction::Hold);
        assert!(c.on_command(ms(1), &names(&["a"]), &[]).rejected.is_some());
        assert!(
            c.on_command(ms(1), &names(&["a"]), &[f64::NAN])
                .rejected
                .is_some()
        );
        assert_eq!(c.watchdog(ms(300)), Watchdog::Tripped);
    }

    #[test]
    fn watchdog_hold_freezes_targets() {
        let mut c = ctl(WatchdogAction::Hold);
        c.step(ms(0), &[Some(0.0), Some(0.0)]);
        c.on_command(ms(0), &names(&["a"]), &[1.0]);
        c.step(ms(10), &[None, None]);
        assert_eq!(c.watchdog(ms(250)), Watchdog::Ok);
        let o = c.step(ms(260), &[None, None]);
        assert_eq!(o.watchdog, Watchdog::Tripped);
        assert!(o.torque);
        // Frozen at the goal it had reached (0.1 after one step, 0.2 now? no: stale before moving).
        let held = o.goals[0];
        let o = c.step(ms(270), &[None, None]);
        assert_eq!(o.goals[0], held);
    }

    #[test]
    fn one_source_stopping_holds_only_its_joints() {
        let mut c = ctl(WatchdogAction::TorqueOff);
        c.step(ms(0), &[Some(0.0), Some(0.0)]);
        c.on_command(ms(0), &names(&["spine"]), &[0.5]);
        for t in 1..40 {
            c.on_command(ms(t * 10), &names(&["a"]), &[1.0]);
            let o = c.step(ms(t * 10), &[None, None]);
            assert!(o.torque);
        }
        // Spine stopped after its first command: it held near where it was at 250 ms.
        let o = c.step(ms(400), &[None, None]);
        assert!(close(o.goals[1], 0.5) || o.goals[1].unwrap() < 0.5);
        assert!(close(o.goals[0], 1.0));
    }

    #[test]
    fn watchdog_torque_off_needs_a_fresh_command() {
        let mut c = ctl(WatchdogAction::TorqueOff);
        c.on_command(ms(0), &names(&["a", "spine"]), &[0.0, 0.0]);
        assert!(c.step(ms(100), &[Some(0.0), Some(0.0)]).torque);
        let o = c.step(ms(300), &[Some(0.4), Some(0.0)]);
        assert!(!o.torque && o.goals.iter().all(Option::is_none));
        assert!(!c.step(ms(310), &[Some(0.4), Some(0.0)]).torque);
        c.on_command(ms(320), &names(&["a"]), &[0.0]);
        let o = c.step(ms(330), &[Some(0.4), Some(0.0)]);
        // Back on, starting from where the limp joint was, stepping toward the target.
        assert!(o.torque);
        assert!(close(o.goals[0], 0.3), "{o:?}");
    }

    #[test]
    fn estop_latches_until_release_and_command() {
        let mut c = ctl(WatchdogAction::Hold);
        c.on_command(ms(0), &names(&["a"]), &[0.5]);
        assert!(c.step(ms(10), &[Some(0.0), Some(0.0)]).torque);
        c.on_estop(true);
        assert!(!c.step(ms(20), &[Some(0.0), Some(0.0)]).torque);
        c.on_command(ms(25), &names(&["a"]), &[0.5]);
        assert!(
            !c.step(ms(30), &[Some(0.0), Some(0.0)]).torque,
            "estop ignores commands"
        );
        c.on_estop(false);
        assert!(
            !c.step(ms(40), &[Some(0.0), Some(0.0)]).torque,
            "release alone does not re-arm"
        );
        c.on_command(ms(45), &names(&["a"]), &[0.5]);
        let o = c.step(ms(50), &[Some(0.05), Some(0.0)]);
        assert!(o.torque && close(o.goals[0], 0.15));
    }

    #[test]
    fn unknown_present_position_sends_nothing_for_that_joint() {
        let mut c = ctl(WatchdogAction::Hold);
        let o = c.step(ms(10), &[None, Some(0.1)]);
        assert_eq!(o.goals[0], None);
        assert!(close(o.goals[1], 0.1));
        c.reset_hardware();
        let o = c.step(ms(20), &[Some(0.2), Some(0.0)]);
        assert!(close(o.goals[0], 0.2) && close(o.goals[1], 0.0));
    }

    #[test]
    fn a_reset_joint_restarts_from_its_present_position() {
        let mut c = ctl(WatchdogAction::Hold);
        c.step(ms(0), &[Some(0.0), Some(0.0)]);
        for t in 1..=5 {
            c.on_command(ms(t * 10), &names(&["a"]), &[1.0]);
            c.step(ms(t * 10), &[None, Some(0.0)]);
        }
        c.reset_joint(0);
        // Unread: nothing to send for it.
        c.on_command(ms(60), &names(&["a"]), &[1.0]);
        assert_eq!(c.step(ms(60), &[None, Some(0.0)]).goals[0], None);
        // Back at -0.2: its goal starts there and steps toward the target.
        c.on_command(ms(70), &names(&["a"]), &[1.0]);
        let o = c.step(ms(70), &[Some(-0.2), Some(0.0)]);
        assert!(close(o.goals[0], -0.1), "{o:?}");
    }

    proptest::proptest! {
        #[test]
        fn goals_stay_in_limits_and_steps(cmds in proptest::collection::vec((-5.0f64..5.0, -5.0f64..5.0), 1..60)) {
            let mut c = ctl(WatchdogAction::Hold);
            let mut prev = c.step(ms(0), &[Some(0.0), Some(0.0)]).goals;
            for (k, (a, s)) in cmds.into_iter().enumerate() {
                let t = ms(10 * (k as u64 + 1));
                c.on_command(t, &names(&["a", "spine"]), &[a, s]);
                let o = c.step(t, &[None, None]);
                for (i, (g, p)) in o.goals.iter().zip(&prev).enumerate() {
                    let (g, p) = (g.unwrap(), p.unwrap());
                    let lim = if i == 0 { 1.0 } else { 0.5 };
                    proptest::prop_assert!(g.abs() <= lim + 1e-12);
                    proptest::prop_assert!((g - p).abs() <= 0.1 + 1e-12);
                }
                prev = o.goals;
            }
        }
    }
}
