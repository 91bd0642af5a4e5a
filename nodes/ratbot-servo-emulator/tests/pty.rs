//! The emulator over a real tty path, driven by the bridge's bus (rustypot + serialport).

use std::{path::PathBuf, time::Duration};

use ratbot_servo::{
    BusError, DynamixelBus, Model, ServoBus,
    bus::le,
    control_table::{self as ct, HardwareError},
    wire::Timing,
};
use ratbot_servo_emulator::{Chain, Emulator};

fn link(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("ratbot-emu-{}-{name}", std::process::id()))
}

fn open(l: &std::path::Path) -> DynamixelBus {
    let timing = Timing {
        baud: 1_000_000,
        return_delay: Duration::from_micros(508),
        latency_timer: Duration::ZERO,
        slack: Duration::from_millis(20),
    };
    DynamixelBus::open(l, timing).unwrap()
}

#[test]
fn ping_read_write_sync_over_the_pty() {
    let l = link("basic");
    let mut chain = Chain::new(Model::Xl330M288, &[1, 2, 3], 1_000_000);
    for s in &mut chain.servos {
        s.set_return_delay_raw(0);
    }
    let emu = Emulator::start(&l, chain).unwrap();
    let mut bus = open(&l);
    for id in 1..=3 {
        bus.ping(id).unwrap();
        let (m, err) = bus.read(id, ct::MODEL_NUMBER, 2).unwrap();
        assert_eq!((le::u16(&m), err), (Some(1200), 0));
    }
    assert_eq!(bus.ping(4), Err(BusError::Timeout { id: Some(4) }));
    for id in 1..=3 {
        bus.write(id, ct::TORQUE_ENABLE, &[1]).unwrap();
    }
    assert!(matches!(
        bus.write(1, ct::OPERATING_MODE, &[3]),
        Err(BusError::Refused { id: 1, code: 7 })
    ));
    let goals: Vec<Vec<u8>> = [1000i32, 2000, 3000]
        .iter()
        .map(|g| g.to_le_bytes().to_vec())
        .collect();
    bus.sync_write(&[1, 2, 3], ct::GOAL_POSITION, &goals)
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    for fast in [true, false] {
        bus.set_fast_sync_read(fast);
        let r = bus.sync_read(&[1, 2, 3], ct::PRESENT_POSITION, 4).unwrap();
        let p: Vec<i32> = r.iter().map(|(d, _)| le::i32(d).unwrap()).collect();
        for (got, want) in p.iter().zip([1000, 2000, 3000]) {
            assert!((got - want).abs() < 20, "fast={fast}: {p:?}");
        }
    }
    let st = emu.with(|c| c.stats.clone());
    assert_eq!(
        st.instructions.get(&ct::instruction::FAST_SYNC_READ),
        Some(&1)
    );
    assert_eq!(st.instructions.get(&ct::instruction::SYNC_WRITE), Some(&1));
}

#[test]
fn faults_are_errors_naming_the_servo() {
    let l = link("faults");
    let emu = Emulator::start(&l, Chain::new(Model::Xl330M288, &[1, 2, 3], 1_000_000)).unwrap();
    let mut bus = open(&l);
    bus.set_fast_sync_read(false);
    emu.with(|c| c.faults.silent = vec![2]);
    let e = bus
        .sync_read(&[1, 2, 3], ct::PRESENT_POSITION, 4)
        .unwrap_err();
    assert_eq!(e.servo(), Some(2), "{e}");
    bus.set_fast_sync_read(true);
    let e = bus
        .sync_read(&[1, 2, 3], ct::PRESENT_POSITION, 4)
        .unwrap_err();
    assert_eq!(e.servo(), Some(2), "{e}");
    emu.with(|c| {
        c.faults.silent.clear();
        c.faults.corrupt = vec![3];
    });
    let e = bus.read(3, ct::PRESENT_POSITION, 4).unwrap_err();
    assert_eq!(e, BusError::Checksum { id: Some(3) });
    let e = bus
        .sync_read(&[1, 2, 3], ct::PRESENT_POSITION, 4)
        .unwrap_err();
    assert_eq!(e, BusError::Checksum { id: Some(3) });
    emu.with(|c| {
        c.faults.corrupt.clear();
        c.servo_mut(1)
            .unwrap()
            .set_hardware_error(HardwareError::OVERLOAD)
    });
    let r = bus.sync_read(&[1, 2, 3], ct::PRESENT_POSITION, 4).unwrap();
    assert_eq!(r[0].1 & ct::status_error::ALERT, ct::status_error::ALERT);
    let (hw, _) = bus.read(1, ct::HARDWARE_ERROR_STATUS, 1).unwrap();
    assert_eq!(hw, vec![HardwareError::OVERLOAD]);
    // Still talking after all of it.
    bus.ping(1).unwrap();
}

#[test]
fn stopping_the_emulator_is_an_unplug() {
    let l = link("unplug");
    let emu = Emulator::start(&l, Chain::new(Model::Xl430W250, &[5], 1_000_000)).unwrap();
    let mut bus = open(&l);
    bus.ping(5).unwrap();
    assert!(bus.alive());
    drop(emu);
    let e = bus.ping(5).unwrap_err();
    assert!(
        matches!(e, BusError::Disconnected(_) | BusError::Timeout { .. }),
        "{e}"
    );
    assert!(!bus.alive());
    let emu = Emulator::start(&l, Chain::new(Model::Xl430W250, &[5], 1_000_000)).unwrap();
    let mut bus = open(&l);
    bus.ping(5).unwrap();
    drop(emu);
}
