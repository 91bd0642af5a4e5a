//! Wall-clock stamps: the one place a node reads the system clock for a message stamp.
//! Nodes whose outputs must replay exactly stamp with their own step time instead
//! (an origin from [`wall_ns`] plus the summed time steps).

use std::time::{Instant, SystemTime, UNIX_EPOCH};

use ratbot_msgs::builtin_interfaces::Time;

/// Nanoseconds since the Unix epoch now (0 for a clock set before 1970).
pub fn wall_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
        .unwrap_or(0)
}

/// Wall-clock nanoseconds at monotonic instant `at` (in the past), or `fallback`.
pub fn wall_ns_at(at: Instant, fallback: i64) -> i64 {
    SystemTime::now()
        .checked_sub(at.elapsed())
        .and_then(|t| t.duration_since(UNIX_EPOCH).ok())
        .map(|d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
        .unwrap_or(fallback)
}

/// Wall-clock time now, as a message stamp.
pub fn stamp_now() -> Time {
    Time::from_nanos(wall_ns())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_instant_in_the_past_is_stamped_before_now() {
        let at = Instant::now();
        std::thread::sleep(std::time::Duration::from_millis(5));
        let then = wall_ns_at(at, -1);
        let now = wall_ns();
        assert!(then > 0 && then <= now - 4_000_000, "{then} vs {now}");
    }
}
