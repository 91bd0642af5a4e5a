//! Every test's `ROS_DOMAIN_ID`, in one place.
//!
//! Tests of one binary run at the same time, and a test that lost a node to another
//! test's domain fails in ways that look like a bug of its own; so every entry has its own
//! ids, and the unit test below fails when two entries overlap. A Rust test takes its id
//! from here (`ratbot_node::testing::domains::NAME`); the shell checks (the Cyclone
//! interop scripts) take theirs from `launch-scripts/test-domains`, which the same unit
//! test reads and checks against this table. Ids are 0..=232 (ROS 2's port arithmetic).
//! To add a test: pick a free id (the collision test names the one it overlaps), add a
//! line.

/// One entry: `count` consecutive ids from `first`.
#[derive(Debug, Clone, Copy)]
pub struct Entry {
    pub name: &'static str,
    pub first: u16,
    pub count: u16,
}

macro_rules! domains {
    ($( $(#[$m:meta])* $name:ident = $first:literal, $count:literal; )*) => {
        $( $(#[$m])* pub const $name: u16 = $first; )*
        /// The whole table (for the collision check).
        pub const ALL: &[Entry] = &[
            $( Entry { name: stringify!($name), first: $first, count: $count }, )*
        ];
    };
}

domains! {
    // tests/tests/gait_spine.rs
    GAIT_SPINE_MID_STANCE = 21, 1;
    GAIT_SPINE_FREQUENCY_CHANGE = 22, 1;
    GAIT_SPINE_BAD_COMMANDS = 23, 1;
    GAIT_SPINE_PARAM_SET = 24, 1;
    GAIT_SPINE_ROS_ARGS_REMAP = 27, 1;
    // tests/tests/robot_bringup.rs
    ROBOT_BRINGUP = 25, 1;
    // tests/tests/imu_node.rs
    IMU_NODE = 26, 1;
    // nodes/ratbot-bench/tests/smoke.rs
    BENCH_SMOKE = 36, 1;
    /// `ratbot-bench run` without `--domain` or `ROS_DOMAIN_ID` (bench-latency.sh).
    BENCH_DEFAULT = 37, 1;
    // tests/tests/bags.rs
    BAG_REPLAY = 45, 1;
    // tests/tests/bridge_faults.rs
    BRIDGE_FAULT_ONE_SILENT = 150, 1;
    BRIDGE_FAULT_TWO_SILENT = 151, 1;
    BRIDGE_FAULT_NOISY = 152, 1;
    // tests/tests/adaptive_spine.rs
    ADAPTIVE_SPINE = 153, 1;
    /// nodes/ratbot-mock/tests/graph.rs: 4 runs (61-64), remeasured on +7 and +11.
    MOCK_GRAPH = 61, 4;
    MOCK_GRAPH_AGAIN_1 = 68, 4;
    MOCK_GRAPH_AGAIN_2 = 72, 4;
    // nodes/ratbot-mock/tests/faults.rs
    MOCK_FAULTS = 65, 1;
    // nodes/ratbot-mock/tests/launch.rs (mock.sh)
    MOCK_SH_BOUNDED_RUN = 66, 1;
    MOCK_SH_DYING_NODE = 67, 1;
    // nodes/lib/ratbot-node/tests/pubsub.rs
    PUBSUB_BETWEEN_CONTEXTS = 101, 1;
    PUBSUB_GARBAGE = 102, 1;
    PUBSUB_PARAM_SERVICE = 103, 1;
    PUBSUB_LISTENER = 104, 1;
    PUBSUB_INLINE = 105, 1;
    PUBSUB_COALESCED = 108, 1;
    // nodes/lib/ratbot-node/tests/event_loop.rs
    PUBSUB_EVENT_LOOP = 106, 1;
    PUBSUB_EVENT_LOOP_FLOOD = 107, 1;
    // nodes/lib/ratbot-node/tests/rosout_diag.rs
    ROSOUT_DIAG = 111, 1;
    // nodes/lib/ratbot-node/tests/realtime.rs
    REALTIME = 113, 1;
    // tests/tests/hostile.rs
    HOSTILE_COMMAND_FLOOD = 170, 1;
    HOSTILE_OVERSIZED = 171, 1;
    HOSTILE_HUGE_FRAGMENTED = 172, 1;
    HOSTILE_FORGED_FRAGMENTS = 175, 1;
    // tests/tests/record_full_disk.rs
    RECORD_FULL_DISK = 173, 1;
    RECORD_CLEAN_STOP = 174, 1;
    // nodes/lib/ratbot-node/tests/params_mirror.rs
    PARAMS_MIRROR = 176, 1;
    // nodes/ratbot-mock/tests/twin_graph.rs (a run and its remeasurement)
    TWIN_GRAPH = 190, 1;
    TWIN_GRAPH_AGAIN = 191, 1;
    // nodes/ratbot-mock/tests/viz.rs
    MOCK_VIZ_REDUCED = 192, 1;
    MOCK_VIZ_MUJOCO = 193, 1;
    // nodes/ratbot-mock/tests/viz_bag.rs
    MOCK_VIZ_BAG = 194, 1;
    // nodes/ratbot-viz/tests/viz_node.rs
    VIZ_NODE = 195, 1;
    // tests/tests/two_hosts.rs
    TWO_HOSTS_LAPTOP_COMMANDS = 210, 1;
    TWO_HOSTS_COMMAND_LEASE = 211, 1;
    TWO_HOSTS_OUTAGE_10S = 212, 1;
    TWO_HOSTS_OUTAGE_PAST_LEASE = 213, 1;
    TWO_HOSTS_OUTAGE_60S = 214, 1;
    TWO_HOSTS_LOSS_5 = 215, 1;
    TWO_HOSTS_LOSS_20 = 216, 1;
    TWO_HOSTS_DDS_INTERFACES = 217, 1;
    TWO_HOSTS_JOINT_COMMANDS = 218, 1;
    TWO_HOSTS_LOOP_TIMING = 228, 1;
    // nodes/lib/ratbot-node/tests/security.rs
    SECURITY_PUBSUB = 220, 1;
    SECURITY_LOCAL_DENY = 221, 1;
    SECURITY_LOCK_ORDER = 229, 1;
    // tests/tests/two_hosts_secured.rs (its refusal tests without the lab: SECURITY_REFUSAL)
    TWO_HOSTS_SECURED_COMMAND = 222, 1;
    TWO_HOSTS_SECURED_INTRUDER = 223, 1;
    SECURITY_REFUSAL = 224, 1;
    TWO_HOSTS_SECURED_RECORD_ALL = 226, 1;
    // ratbot-bench --secured (bench-latency.sh --secured)
    BENCH_SECURED = 225, 1;
    // tests/tests/bringup_status.rs
    BRINGUP_STATUS = 230, 1;
    BRINGUP_STATUS_MOCK_SH = 231, 1;
}

/// The shell checks' ids (`name id` lines, `#` comments), read by the scripts themselves.
pub const SHELL_TABLE: &str = "launch-scripts/test-domains";

/// The entries of a [`SHELL_TABLE`] text; errors name the bad line.
pub fn parse_shell_table(text: &str) -> Result<Vec<Entry>, String> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut it = line.split_whitespace();
        let (Some(name), Some(id), None) = (it.next(), it.next(), it.next()) else {
            return Err(format!("line {}: want `name id`, got {line:?}", i + 1));
        };
        let first = id
            .parse::<u16>()
            .map_err(|e| format!("line {}: id {id:?}: {e}", i + 1))?;
        // The names live as long as the program: the table is a compile-time string.
        out.push(Entry {
            name: Box::leak(name.to_string().into_boxed_str()),
            first,
            count: 1,
        });
    }
    Ok(out)
}

/// Pairs of entries whose ids overlap, and entries beyond 232, as messages.
pub fn collisions(entries: &[Entry]) -> Vec<String> {
    let mut bad = Vec::new();
    for (i, a) in entries.iter().enumerate() {
        if a.count == 0 || a.first + a.count - 1 > crate::context::MAX_DOMAIN_ID {
            bad.push(format!(
                "{} ({}, {} ids) is out of 0..=232",
                a.name, a.first, a.count
            ));
        }
        for b in &entries[i + 1..] {
            if a.first < b.first + b.count && b.first < a.first + a.count {
                bad.push(format!(
                    "{} ({}..{}) overlaps {} ({}..{})",
                    a.name,
                    a.first,
                    a.first + a.count,
                    b.name,
                    b.first,
                    b.first + b.count
                ));
            }
        }
    }
    bad
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_two_tests_share_a_domain() {
        let shell = parse_shell_table(include_str!("../../../../../launch-scripts/test-domains"))
            .expect("launch-scripts/test-domains");
        assert!(!shell.is_empty());
        let all: Vec<Entry> = ALL.iter().copied().chain(shell).collect();
        let bad = collisions(&all);
        assert!(bad.is_empty(), "domain ids collide:\n{}", bad.join("\n"));
    }

    #[test]
    fn the_check_finds_an_overlap_and_a_bad_line() {
        let e = |name, first, count| Entry { name, first, count };
        assert!(collisions(&[e("a", 61, 4), e("b", 65, 1)]).is_empty());
        assert_eq!(collisions(&[e("a", 61, 4), e("b", 64, 1)]).len(), 1);
        assert_eq!(collisions(&[e("a", 232, 2)]).len(), 1);
        assert!(parse_shell_table("x 1 2").is_err());
        assert!(parse_shell_table("x abc").is_err());
        let t = parse_shell_table("# c\n\ninterop 140  # cyclone\n").unwrap();
        assert_eq!((t[0].name, t[0].first), ("interop", 140));
    }
}
