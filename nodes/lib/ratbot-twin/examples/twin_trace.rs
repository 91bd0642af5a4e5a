//! Prints one closed-loop twin run as CSV (every 10th step):
//! `cargo run --release -p ratbot-twin --features mujoco --example twin_trace -- CONTROLLER HZ SECONDS [SEED] [ROBOT.toml]`
use ratbot_core::RobotDescription;
use ratbot_core::spine::ControllerKind;
use ratbot_sim::SimParams;
use ratbot_twin::closed_loop::TwinLoop;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let controller = match args.first().map(String::as_str) {
        Some("non-spine") => ControllerKind::NonSpine,
        Some("spine") => ControllerKind::Spine,
        _ => ControllerKind::BalanceSpine,
    };
    let f: f64 = args.get(1).map_or(Ok(1.3), |s| s.parse())?;
    let secs: f64 = args.get(2).map_or(Ok(5.0), |s| s.parse())?;
    let seed: u64 = args.get(3).map_or(Ok(1), |s| s.parse())?;
    let robot = RobotDescription::load(args.get(4).map(std::path::Path::new))?;
    let mut cl = TwinLoop::new(&robot, &SimParams::default(), controller, f, seed)?;
    println!("t,phase,roll,pitch,x,z,spine_cmd,spine,lf,rf,lh,rh,body_contact,dis");
    let n = (secs / 0.002).round() as usize;
    for i in 0..n {
        let s = cl.step(0.002)?;
        if i % 10 == 0 {
            let t = &s.sample.sim.truth;
            let c = s.extra.contacts.map(u8::from);
            println!(
                "{:.3},{:.3},{:.4},{:.4},{:.4},{:.4},{:.3},{:.3},{},{},{},{},{},{:.4}",
                s.sample.sim.time,
                s.sample.gait_phase,
                t.roll.to_degrees(),
                t.pitch.to_degrees(),
                s.extra.trunk.x,
                s.extra.trunk.z,
                s.sample.targets[8],
                s.sample.sim.position[8],
                c[0],
                c[1],
                c[2],
                c[3],
                u8::from(s.extra.body_contact),
                t.dis.unwrap_or(f64::NAN) * 1e3
            );
        }
    }
    Ok(())
}
