//! Bytes on the wire per control cycle: the bridge's real packets (counted by the emulator
//! over the pty) against the Protocol 2.0 minimum, and the loop rates that leaves.

use std::{fmt::Write, path::Path};

use ratbot_servo::{Model, ServoMap, wire::CycleBudget};
use ratbot_servo_emulator::{Chain, Emulator};

use crate::hw::Hardware;

/// Runs `cycles` bridge cycles (read positions, write goals) on `n` emulated servos and
/// returns the report text.
pub fn report(n: usize, cycles: u32, link: &Path) -> anyhow::Result<String> {
    anyhow::ensure!((1..=252).contains(&n), "servos must be 1..=252");
    let ids: Vec<u8> = (1..=n as u8).collect();
    let mut text = String::new();
    writeln!(text, "servos: {n} (XL330, 4-byte Goal/Present Position)")?;
    writeln!(
        text,
        "{:<16} {:>8} {:>8} {:>8} {:>8} | {:>9} {:>9} {:>9} {:>9}",
        "read", "tx B", "rx B", "total", "minimum", "1M rd0", "1M rd500", "4M rd0", "4M rd500"
    )?;
    for fast in [true, false] {
        let mut chain = Chain::new(Model::Xl330M288, &ids, 1_000_000);
        for s in &mut chain.servos {
            s.set_return_delay_raw(0);
        }
        let emu = Emulator::start(link, chain)?;
        let mut map_text = format!(
            "[bus]\nport = \"{}\"\nbaud = 1000000\nfast_sync_read = {fast}\n",
            link.display()
        );
        for id in &ids {
            write!(
                map_text,
                "[[joint]]\nname = \"j{id}\"\nid = {id}\nmodel = \"xl330\"\nmin_rad = -1.0\nmax_rad = 1.0\n"
            )?;
        }
        let map = ServoMap::parse(&map_text)?;
        let mut hw = Hardware::bring_up(
            &map,
            1,
            std::time::Duration::ZERO,
            crate::hw::DropoutConfig::default(),
        )?;
        hw.set_torque(true)?;
        let before = emu.with(|c| c.stats.clone());
        for k in 0..cycles {
            let p = hw.read_positions(&mut || false)?.unwrap_or_default();
            let goals: Vec<Option<f64>> = p
                .iter()
                .map(|x| x.map(|x| x + 0.001 * f64::from(k % 7)))
                .collect();
            hw.write_goals(&goals)?;
        }
        // Let the emulator take in the last Sync Write before counting.
        std::thread::sleep(std::time::Duration::from_millis(50));
        let after = emu.with(|c| c.stats.clone());
        drop(hw);
        drop(emu);
        let tx = (after.rx_bytes - before.rx_bytes) as f64 / f64::from(cycles);
        let rx = (after.tx_bytes - before.tx_bytes) as f64 / f64::from(cycles);
        let min = CycleBudget::minimum(n, 4, fast);
        let measured = CycleBudget {
            tx_bytes: tx.round() as usize,
            rx_bytes: rx.round() as usize,
            replies: min.replies,
        };
        writeln!(
            text,
            "{:<16} {:>8.1} {:>8.1} {:>8.1} {:>8} | {:>7.0}Hz {:>7.0}Hz {:>7.0}Hz {:>7.0}Hz",
            if fast { "fast sync read" } else { "sync read" },
            tx,
            rx,
            tx + rx,
            min.tx_bytes + min.rx_bytes,
            measured.max_rate_hz(1_000_000, 0),
            measured.max_rate_hz(1_000_000, 500),
            measured.max_rate_hz(4_000_000, 0),
            measured.max_rate_hz(4_000_000, 500),
        )?;
    }
    writeln!(
        text,
        "rates: 10 bits/byte (8N1) plus one Return Delay Time per status packet (rd0 = 0 us as the bridge sets it, rd500 = factory 500 us); USB latency and host turnaround not included"
    )?;
    Ok(text)
}
