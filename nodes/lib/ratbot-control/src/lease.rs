//! The command lease: with it, a gait that hears no command for the lease's length slows
//! to a stand on its own, and the next command resumes it.
//!
//! Time is the caller's: every method takes "now" in seconds on one clock (the gait node
//! passes its gait time, the sum of its loop's time steps, which is also what it stamps on
//! `/gait/state`), so a replay or a test drives it exactly. Nothing here reads a clock.
//!
//! Slowing down: the stride frequency in effect at expiry ramps linearly to 0 over
//! `ramp` seconds, but not below [`STAND_FLOOR_HZ`] (or the frequency at expiry, if lower)
//! until the stride reaches a stance switch (phase 0 or 1/2), where the frequency goes to
//! 0 exactly at the switch: both swing feet are then on the ground, and the gait's
//! standing pose (all four feet down) follows without lifting a foot.

/// Lowest frequency of the ramp before the stand, Hz: at it the stride reaches the next
/// stance switch within 1 s.
pub const STAND_FLOOR_HZ: f64 = 0.5;

/// What the lease did at a check, for the node to say on `/diagnostics` and `/rosout`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LeaseEvent {
    /// No command for `silent` seconds (at least the lease): slowing to a stand from
    /// `from_hz`.
    Expired { silent: f64, from_hz: f64 },
    /// A command arrived after an expiry.
    Resumed,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// Commands arrive: the commanded frequency applies.
    Live,
    /// Expired at `at` (lease clock) while running at `from_hz`.
    Ramping { at: f64, from_hz: f64 },
    /// Standing (frequency 0) until a command arrives.
    Stood,
}

#[derive(Debug, Clone, PartialEq)]
pub struct CommandLease {
    length: f64,
    ramp: f64,
    last_command: f64,
    phase: Phase,
}

impl CommandLease {
    /// A lease of `length` seconds (> 0) with a ramp of `ramp` seconds (>= 0), starting
    /// at `now` as if a command had just arrived.
    pub fn new(length: f64, ramp: f64, now: f64) -> Result<Self, String> {
        if !(length.is_finite() && length > 0.0) {
            return Err(format!("command lease must be > 0 s, got {length}"));
        }
        if !(ramp.is_finite() && ramp >= 0.0) {
            return Err(format!("command lease ramp must be >= 0 s, got {ramp}"));
        }
        Ok(CommandLease {
            length,
            ramp,
            last_command: now,
            phase: Phase::Live,
        })
    }

    pub fn length(&self) -> f64 {
        self.length
    }

    /// True while slowing down or standing for lack of commands.
    pub fn expired(&self) -> bool {
        self.phase != Phase::Live
    }

    /// Seconds since the last command.
    pub fn silent_for(&self, now: f64) -> f64 {
        (now - self.last_command).max(0.0)
    }

    /// A valid command (or parameter change) arrived at `now`.
    pub fn renew(&mut self, now: f64) -> Option<LeaseEvent> {
        self.last_command = now;
        let was = self.phase;
        self.phase = Phase::Live;
        (was != Phase::Live).then_some(LeaseEvent::Resumed)
    }

    /// The frequency to run the next step of `dt` seconds with, starting at `now` with
    /// the stride at `phase` (in [0, 1)); `commanded` is what the last command asked for.
    /// Returns an event when the lease expires at this step.
    pub fn frequency(
        &mut self,
        now: f64,
        commanded: f64,
        phase: f64,
        dt: f64,
    ) -> (f64, Option<LeaseEvent>) {
        let mut event = None;
        if self.phase == Phase::Live {
            if now - self.last_command < self.length {
                return (commanded, None);
            }
            event = Some(LeaseEvent::Expired {
                silent: self.silent_for(now),
                from_hz: commanded,
            });
            self.phase = if commanded > 0.0 {
                Phase::Ramping {
                    at: now,
                    from_hz: commanded,
                }
            } else {
                Phase::Stood
            };
        }
        let Phase::Ramping { at, from_hz } = self.phase else {
            return (0.0, event);
        };
        let ramped = if self.ramp > 0.0 {
            from_hz * (1.0 - (now - at) / self.ramp)
        } else {
            0.0
        };
        let f = ramped.max(STAND_FLOOR_HZ.min(from_hz));
        // Distance in stride to the next stance switch; a step that would reach or pass
        // it is shortened in frequency to end exactly on it.
        let to_switch = {
            let next = if phase < 0.5 { 0.5 } else { 1.0 };
            next - phase
        };
        if dt > 0.0 && f * dt >= to_switch {
            self.phase = Phase::Stood;
            return (to_switch / dt, event);
        }
        if dt <= 0.0 && to_switch >= 0.5 {
            // Exactly on a switch: stand now.
            self.phase = Phase::Stood;
            return (0.0, event);
        }
        (f, event)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(
        lease: &mut CommandLease,
        t: &mut f64,
        phase: &mut f64,
        commanded: f64,
        dt: f64,
        steps: usize,
    ) -> Vec<(f64, Option<LeaseEvent>)> {
        (0..steps)
            .map(|_| {
                let (f, e) = lease.frequency(*t, commanded, *phase, dt);
                *phase = (*phase + f * dt).rem_euclid(1.0);
                // Land on the switch exactly as the gait does.
                if (*phase - 0.5).abs() < 1e-9 {
                    *phase = 0.5;
                } else if *phase > 1.0 - 1e-9 || *phase < 1e-9 {
                    *phase = 0.0;
                }
                *t += dt;
                (f, e)
            })
            .collect()
    }

    #[test]
    fn refuses_bad_lengths() {
        assert!(CommandLease::new(0.0, 1.0, 0.0).is_err());
        assert!(CommandLease::new(f64::NAN, 1.0, 0.0).is_err());
        assert!(CommandLease::new(1.0, -1.0, 0.0).is_err());
        assert!(CommandLease::new(1.0, 0.0, 0.0).is_ok());
    }

    #[test]
    fn commands_keep_it_alive() {
        let mut l = CommandLease::new(1.0, 1.0, 0.0).unwrap();
        let (mut t, mut ph) = (0.0, 0.1);
        for _ in 0..10 {
            let out = run(&mut l, &mut t, &mut ph, 2.0, 0.005, 100);
            assert!(out.iter().all(|&(f, e)| f == 2.0 && e.is_none()));
            assert_eq!(l.renew(t), None);
        }
        assert!(!l.expired());
    }

    #[test]
    fn expiry_ramps_down_and_stands_on_a_stance_switch() {
        let mut l = CommandLease::new(0.5, 1.0, 0.0).unwrap();
        let (mut t, mut ph) = (0.0, 0.3);
        let out = run(&mut l, &mut t, &mut ph, 2.0, 0.005, 2000);
        // Commanded frequency until the lease runs out at 0.5 s (step 100).
        assert!(out[..100].iter().all(|&(f, e)| f == 2.0 && e.is_none()));
        let expired: Vec<usize> = (0..out.len()).filter(|&i| out[i].1.is_some()).collect();
        assert_eq!(expired, vec![100], "one expiry event");
        assert!(matches!(
            out[100].1,
            Some(LeaseEvent::Expired { from_hz, .. }) if from_hz == 2.0
        ));
        // Never rises, never below 0, ends at exactly 0 and stays there.
        for w in out[100..].windows(2) {
            assert!(w[1].0 <= w[0].0 + 1e-12, "{} then {}", w[0].0, w[1].0);
        }
        let stood = out.iter().position(|&(f, _)| f == 0.0).expect("stands");
        assert!(out[stood..].iter().all(|&(f, _)| f == 0.0));
        // Within ramp + the longest floor wait (half a stride at the floor) of expiry.
        let stood_at = stood as f64 * 0.005;
        assert!(
            stood_at <= 0.5 + 1.0 + 0.5 / STAND_FLOOR_HZ + 0.01,
            "{stood_at}"
        );
        // ...on a stance switch.
        assert!(ph == 0.0 || ph == 0.5, "stood at phase {ph}");
        assert!(l.expired());
        // A command resumes at once.
        assert_eq!(l.renew(t), Some(LeaseEvent::Resumed));
        assert_eq!(l.frequency(t, 1.3, ph, 0.005), (1.3, None));
    }

    #[test]
    fn no_ramp_still_waits_for_the_switch() {
        let mut l = CommandLease::new(0.2, 0.0, 0.0).unwrap();
        let (mut t, mut ph) = (0.0, 0.0);
        let out = run(&mut l, &mut t, &mut ph, 1.0, 0.01, 200);
        let first_zero = out.iter().position(|&(f, _)| f == 0.0).unwrap();
        assert!(ph == 0.5 || ph == 0.0);
        // Phase at expiry 0.2: floor 0.5 Hz reaches 0.5 in 0.6 s.
        assert!(
            (first_zero as f64 * 0.01 - 0.81).abs() < 0.02,
            "{first_zero}"
        );
    }

    #[test]
    fn expiry_while_standing_stays_standing() {
        let mut l = CommandLease::new(0.1, 1.0, 0.0).unwrap();
        let (f, e) = l.frequency(0.2, 0.0, 0.25, 0.005);
        assert_eq!(f, 0.0);
        assert!(matches!(e, Some(LeaseEvent::Expired { .. })));
        assert_eq!(l.frequency(0.3, 0.0, 0.25, 0.005), (0.0, None));
    }
}
