//! `ratbot-servo-bench --servos 9`: bytes per control cycle and the loop rates they leave.
//! `ratbot-servo-bench --faults`: e-stop latency and loop rate under bus faults.

use clap::Parser;

mod bus;

#[derive(Parser)]
#[command(
    about = "Servo bus bench: bytes per control cycle, loop rates, e-stop latency under bus faults (on the emulator)"
)]
struct Cli {
    /// Number of servos.
    #[arg(long, default_value_t = 9)]
    servos: usize,
    /// Cycles to average over.
    #[arg(long, default_value_t = 200)]
    cycles: u32,
    /// Instead: e-stop latency and loop rate with no fault, silent servos, drops, corruption.
    #[arg(long)]
    faults: bool,
    /// E-stops per fault row (with --faults).
    #[arg(long, default_value_t = 100)]
    estops: u32,
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    ratbot_node::init_logging().map_err(|e| anyhow::anyhow!("{e}"))?;
    let link = std::env::temp_dir().join(format!("ratbot-servo-bench-{}", std::process::id()));
    if cli.faults {
        print!("{}", bus::faults_report(cli.estops, &link)?);
        return Ok(());
    }
    print!("{}", bus::report(cli.servos, cli.cycles, &link)?);
    Ok(())
}
