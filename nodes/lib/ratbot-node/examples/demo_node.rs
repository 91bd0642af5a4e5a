//! Minimal ratbot node: params, publisher, subscription, 200 Hz loop, clean shutdown.
//!
//! `launch-scripts/netns-run cargo run -p ratbot-node --example demo_node -- --name demo`

use clap::Parser;
use ratbot_node::{
    NodeArgs, NodeBuilder, ParamDecl, ParameterValue, Rate, Shutdown, Status, init_logging, qos,
    ratbot_msgs::std_msgs::Header,
};

#[derive(Parser)]
#[command(about = "Demo ratbot node: the shape every node's main has")]
struct Cli {
    #[command(flatten)]
    node: NodeArgs,
    /// Loop rate in Hz.
    #[arg(long, default_value_t = 200.0)]
    rate: f64,
}

fn main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    ratbot_node::run(node_main())
}

async fn node_main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    init_logging()?;
    let cli: Cli = ratbot_node::parse_cli(|c: &mut Cli| &mut c.node)?;

    let mut node = NodeBuilder::new("demo")
        .args(&cli.node)
        .param(ParamDecl::double("gain", 1.0).range(0.0, 10.0))
        .param(ParamDecl::boolean("enabled", true))
        .build()?;
    let mut changes = node.params().subscribe();
    let out = node.publisher::<Header>("/demo/out", qos::reliable())?;
    let input = node.subscription::<Header>("/demo/in", qos::reliable())?;
    let diag = node.diagnostics()?;
    let shutdown = Shutdown::on_signals()?;
    let mut rate = Rate::new(cli.rate);
    let mut gain = node.params().get_f64("gain").unwrap_or(1.0);

    tracing::info!(node = node.fully_qualified_name(), "running");
    loop {
        tokio::select! {
            _ = shutdown.wait() => break,
            Ok(ch) = changes.recv() => {
                if let ("gain", ParameterValue::Double(g)) = (ch.name.as_str(), &ch.value) {
                    gain = *g;
                }
            }
            (msg, _) = input.recv() => tracing::debug!(frame = %msg.frame_id, "input"),
            tick = rate.tick() => {
                if tick.index % 200 == 0 {
                    diag.publish([Status::ok("loop", "running")
                        .kv("gain", gain)
                        .kv("missed_ticks", rate.stats().missed)])?;
                }
                out.publish(Header { frame_id: format!("tick {}", tick.index), ..Default::default() })?;
            }
        }
    }
    tracing::info!("stopped");
    drop((out, input, diag));
    node.close().await;
    Ok(())
}
