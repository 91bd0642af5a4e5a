//! Probe: balance-spine against adaptive-balance-spine (lag only, CoM only, both) in the
//! reduced model. `cargo run --release -p ratbot-sim --example adaptive_probe -- DX DY`
use ratbot_core::RobotDescription;
use ratbot_core::spine::ControllerKind;
use ratbot_sim::closed_loop::ClosedLoop;
use ratbot_sim::metrics::HalfStrideMetrics;
use ratbot_sim::{SimModel, SimParams};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dx: f64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let dy: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let gain: f64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(0.02);
    let truth = RobotDescription::rat();
    let mut believed = truth.clone();
    believed.body.cx += dx;
    believed.body.cy += dy;
    let model = SimModel::new(&truth, SimParams::default());
    for f in [0.5, 1.3, 2.1, 2.9, 3.3, 4.5] {
        let mut line = format!("f={f}:");
        for (name, c, lag, com) in [
            ("non", ControllerKind::NonSpine, false, false),
            ("bal", ControllerKind::BalanceSpine, false, false),
            ("lag", ControllerKind::AdaptiveBalanceSpine, true, false),
            ("com", ControllerKind::AdaptiveBalanceSpine, false, true),
            ("both", ControllerKind::AdaptiveBalanceSpine, true, true),
        ] {
            let mut cl = ClosedLoop::new(&believed, model.clone(), c, f, 7).unwrap();
            cl.adaptive.cfg.lag_compensation = lag;
            cl.adaptive.cfg.com_estimation = com;
            cl.adaptive.cfg.com_gain = gain;
            let mut m = HalfStrideMetrics::new(2);
            let mut mid = Vec::new();
            for _ in 0..5000 {
                let s = cl.step(0.002).unwrap();
                let (r, p) = s.sim.imu.roll_pitch();
                m.push(s.gait_phase, r, p, s.sim.truth.dis, s.spine.saturated);
                let q = s.gait_phase * 4.0;
                if (q - q.round()).abs() < 1e-9 && (q.round() as i64) % 2 == 1 {
                    let plan = s.spine.amplitude * s.spine.warped_phase.cos();
                    mid.push((s.sim.position[8] - plan).abs());
                }
            }
            let sm = m.summary();
            let off = cl.adaptive.com.offset();
            let skip = mid.len() / 5;
            let worst = mid[skip..].iter().copied().fold(0.0, f64::max);
            line += &format!(
                " {name} {:.2}deg/{:.1}mm/R{:.3}",
                sm.mean_roll.to_degrees(),
                sm.mean_abs_dis_mid_stance * 1e3,
                worst
            );
            if com {
                line += &format!("[{:+.1},{:+.1}mm]", off.x * 1e3, off.y * 1e3);
            }
            if lag {
                line += &format!("[tau {:.1}ms]", cl.adaptive.lag.lag(&cl.adaptive.cfg) * 1e3);
            }
        }
        println!("{line}");
    }
}
