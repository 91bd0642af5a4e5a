//! Every binary's `--help` starts with what it is: its own one-line description, not the
//! runtime's shared flags (clap used to take the flattened `NodeArgs` doc comment as every
//! node's `about`).

use std::collections::HashSet;
use std::process::Command;

use ratbot_system_tests::bin_dir;

const BINARIES: &[&str] = &[
    "ratbot-bag",
    "ratbot-bench",
    "ratbot-ctl",
    "ratbot-experiment",
    "ratbot-gait",
    "ratbot-imu",
    "ratbot-mock",
    "ratbot-model",
    "ratbot-play",
    "ratbot-record",
    "ratbot-rtps-topics",
    "ratbot-servo-bench",
    "ratbot-servo-bridge",
    "ratbot-servo-emulator",
    "ratbot-spine",
    "ratbot-viz",
];

#[test]
fn every_help_starts_with_what_the_binary_is() {
    let mut seen = HashSet::new();
    for name in BINARIES {
        let path = bin_dir().join(name);
        let out = Command::new(&path)
            .arg("--help")
            .output()
            .unwrap_or_else(|e| {
                panic!(
                    "{}: {e} (cargo build --workspace --bins first)",
                    path.display()
                )
            });
        assert!(out.status.success(), "{name} --help failed: {out:?}");
        let text = String::from_utf8_lossy(&out.stdout);
        let first = text.lines().next().unwrap_or("").trim();
        assert!(
            first.split_whitespace().count() >= 3
                && !first.starts_with("Usage:")
                && !first.contains("every ratbot node"),
            "{name} --help starts with {first:?}"
        );
        assert!(
            seen.insert(first.to_string()),
            "{name} --help starts like another binary's: {first:?}"
        );
    }
}
