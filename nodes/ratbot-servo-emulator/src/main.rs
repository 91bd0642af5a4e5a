//! `ratbot-servo-emulator --port-link PATH --ids 1-9 --model xl330`: emulated servos on a
//! pty, reachable as the serial port `PATH`, until SIGINT/SIGTERM.

use std::{
    path::PathBuf,
    sync::{Arc, atomic::AtomicBool},
    time::Duration,
};

use anyhow::{Context, bail};
use clap::Parser;
use ratbot_servo::Model;
use ratbot_servo_emulator::{Chain, Emulator, parse_ids};

#[derive(Parser)]
#[command(about = "Emulated DYNAMIXEL Protocol 2.0 servos on a pseudo-terminal")]
struct Cli {
    /// Symlink to create to the pty slave (open it as the serial port).
    #[arg(long)]
    port_link: PathBuf,
    /// Servo ids, e.g. `1-9` or `1,2,5-7`.
    #[arg(long, default_value = "1-9")]
    ids: String,
    #[arg(long, default_value = "xl330", help = format!("Model, as spelled in a servo map: {} (xl330 = xl330-m288)", Model::known()))]
    model: String,
    /// Baud Rate the servos report (the pty itself has no bit rate).
    #[arg(long, default_value_t = 1_000_000)]
    baud: u32,
    /// Return Delay Time of every servo, us (factory value 500).
    #[arg(long, default_value_t = 500)]
    return_delay_us: u32,
    /// Motion time constant, ms.
    #[arg(long, default_value_t = 30.0)]
    tau_ms: f64,
    /// Probability of dropping a status packet.
    #[arg(long, default_value_t = 0.0)]
    drop: f64,
    /// Probability of a wrong CRC in a status packet.
    #[arg(long, default_value_t = 0.0)]
    corrupt: f64,
    /// Extra delay before every answer, ms.
    #[arg(long, default_value_t = 0)]
    delay_ms: u64,
    /// Deliver bytes at once instead of holding each packet for its time on the wire.
    #[arg(long)]
    no_wire_time: bool,
    /// Servos unplugged from the chain (never hear or answer), e.g. `3` or `3,4`.
    #[arg(long)]
    silent: Option<String>,
    /// Latch a hardware error: `ID:BITS`, e.g. `2:0x04` (overheating). Repeatable.
    #[arg(long)]
    hw_error: Vec<String>,
}

fn main() -> anyhow::Result<()> {
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    let Some(model) = Model::parse(&cli.model) else {
        bail!("unknown model {:?} (known: {})", cli.model, Model::known());
    };
    let ids = parse_ids(&cli.ids).map_err(anyhow::Error::msg)?;
    if cli.return_delay_us > 508 {
        bail!("--return-delay-us is at most 508");
    }
    let mut chain = Chain::new(model, &ids, cli.baud);
    chain.tau = cli.tau_ms / 1000.0;
    chain.wire_time = !cli.no_wire_time;
    chain.faults.drop_probability = cli.drop;
    chain.faults.corrupt_probability = cli.corrupt;
    chain.faults.delay = Duration::from_millis(cli.delay_ms);
    if let Some(s) = &cli.silent {
        chain.faults.silent = parse_ids(s).map_err(anyhow::Error::msg)?;
    }
    let rdt = (cli.return_delay_us / 2) as u8;
    for s in &mut chain.servos {
        s.set_return_delay_raw(rdt);
    }
    for h in &cli.hw_error {
        let (id, bits) = h.split_once(':').context("--hw-error takes ID:BITS")?;
        let id: u8 = id.parse().context("--hw-error id")?;
        let bits = bits.trim_start_matches("0x");
        let bits = u8::from_str_radix(bits, 16).context("--hw-error bits (hex)")?;
        chain
            .servo_mut(id)
            .with_context(|| format!("--hw-error: no servo {id}"))?
            .set_hardware_error(bits);
    }
    let emu = Emulator::start(&cli.port_link, chain)
        .with_context(|| format!("cannot start the emulator on {}", cli.port_link.display()))?;
    eprintln!(
        "ratbot-servo-emulator: {} x {} (ids {}) on {} -> {}",
        ids.len(),
        model.name(),
        cli.ids,
        cli.port_link.display(),
        emu.slave_path().display()
    );
    let stop = Arc::new(AtomicBool::new(false));
    signal_hook::flag::register(signal_hook::consts::SIGINT, stop.clone())?;
    signal_hook::flag::register(signal_hook::consts::SIGTERM, stop.clone())?;
    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let chain = emu.stop();
    eprintln!(
        "ratbot-servo-emulator: stopped; rx {} B, tx {} B, bad CRC {}",
        chain.stats.rx_bytes, chain.stats.tx_bytes, chain.stats.bad_crc
    );
    Ok(())
}
