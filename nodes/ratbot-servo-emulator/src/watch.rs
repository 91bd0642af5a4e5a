//! Watching servos come back on the bus, for the bridge's fault tests: the first goal each
//! one holds with torque on, and the largest goal step beyond a step limit between looks.

use std::collections::BTreeMap;
use std::time::Instant;

use crate::chain::Chain;

/// A returning servo's goal, looked at again and again.
#[derive(Debug, Clone)]
pub struct ReturnWatch {
    ids: Vec<u8>,
    rad_per_ms: f64,
    first: BTreeMap<u8, i32>,
    last: BTreeMap<u8, (i32, Instant)>,
    max_excess: f64,
}

impl ReturnWatch {
    /// Watches `ids`, whose goals may move at most `max_rad_per_s`.
    pub fn new(ids: &[u8], max_rad_per_s: f64) -> Self {
        Self {
            ids: ids.to_vec(),
            rad_per_ms: max_rad_per_s / 1e3,
            first: BTreeMap::new(),
            last: BTreeMap::new(),
            max_excess: 0.0,
        }
    }

    /// One look at the chain. A goal step larger than the step limit allows in the time
    /// since the last look, plus 30 ticks, is a jump. (The bridge limits the step per
    /// cycle, and a late cycle followed by one on schedule puts two steps, 26 ticks at 200 Hz
    /// and 4 rad/s, into one interval; a jump to a stale goal is hundreds of ticks.)
    pub fn look(&mut self, chain: &Chain) {
        let now = Instant::now();
        for &id in &self.ids {
            let Some(s) = chain.servo(id) else { continue };
            if !s.torque() {
                self.last.remove(&id);
                continue;
            }
            self.first.entry(id).or_insert(s.goal());
            if let Some((g, at)) = self.last.get(&id) {
                // Pulses per radian of this servo's model.
                let per_rad = f64::from(s.model().table().ticks_per_rev) / std::f64::consts::TAU;
                let allowed =
                    self.rad_per_ms * per_rad * now.duration_since(*at).as_secs_f64() * 1e3 + 30.0;
                self.max_excess = self
                    .max_excess
                    .max(f64::from((s.goal() - g).abs()) - allowed);
            }
            self.last.insert(id, (s.goal(), now));
        }
    }

    /// The first goal `id` held with torque on.
    pub fn first_goal(&self, id: u8) -> Option<i32> {
        self.first.get(&id).copied()
    }

    /// The largest goal step beyond the step limit seen, ticks (<= 0: none).
    pub fn max_excess(&self) -> f64 {
        self.max_excess
    }
}
