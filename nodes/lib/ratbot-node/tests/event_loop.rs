//! Where a node's DDS event loop runs (`src/event_loop.rs`). DDS tests: run only inside
//! `launch-scripts/netns-run`. The tests here run one at a time: a flood in one would
//! move the other's loop off its runtime too (the load is measured in wall time).

use std::time::{Duration, Instant};

use ratbot_node::testing::domains;
use ratbot_node::{
    DdsConfig, EventLoopPlace, NodeBuilder, event_loop::FLOOD_THREAD_NAME, qos,
    testing::require_netns,
};

static ONE_AT_A_TIME: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

mod common;
use common::{DISCOVERY_TIMEOUT, Good, ListeningEcho, good_type, node};

/// Threads of this process named `name` (as `/proc` keeps it: at most 15 bytes).
fn threads_named(name: &str) -> usize {
    std::fs::read_dir("/proc/self/task")
        .expect("/proc/self/task")
        .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("comm")).ok())
        .filter(|comm| comm.trim_end() == name)
        .count()
}

/// Waits until no loop of this process is on a thread of its own (discovery in a debug
/// build on a loaded machine can move one out for a while).
async fn all_loops_on_their_runtime() {
    let deadline = Instant::now() + Duration::from_secs(15);
    while threads_named(FLOOD_THREAD_NAME) > 0 {
        assert!(Instant::now() < deadline, "a loop stayed off its runtime");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// By default a node's DDS event loop is a task on its runtime: rustdds's loop thread is
/// gone, a sample is handled on the runtime's own thread, and the loop ends with the node.
#[tokio::test]
async fn event_loop_runs_on_the_node_runtime() {
    require_netns();
    let _alone = ONE_AT_A_TIME.lock().await;
    let thread = || std::thread::current().name().unwrap_or("").to_string();
    let runtime_thread = thread();
    let tasks_before = tokio::runtime::Handle::current()
        .metrics()
        .num_alive_tasks();
    let mut a = node("loop_talker", domains::PUBSUB_EVENT_LOOP);
    let mut b = node("loop_echo", domains::PUBSUB_EVENT_LOOP);
    let pair = ListeningEcho::new(&mut a, &mut b, "loop", |_| {});
    let (p, echoes) = (&pair.to, &pair.echoes);
    pair.connect().await;
    all_loops_on_their_runtime().await;
    while echoes.try_recv().is_some() {}
    pair.seen.lock().unwrap().clear();

    // Echoes are read as they come: the reader keeps only its last 10.
    let mut echoed = Vec::new();
    for seq in 1000..1200u64 {
        p.publish(Good {
            seq,
            sent_ns: 0,
            text: "x".into(),
        })
        .unwrap();
        tokio::time::sleep(Duration::from_millis(1)).await;
        while let Some((m, _)) = echoes.try_recv() {
            echoed.push(m.seq);
        }
    }
    while echoed.len() < 200 {
        let (m, _) = tokio::time::timeout(Duration::from_secs(5), echoes.recv())
            .await
            .unwrap_or_else(|_| panic!("{} of 200 echoes came back", echoed.len()));
        echoed.push(m.seq);
    }
    assert_eq!(echoed, (1000..1200).collect::<Vec<_>>(), "echoes in order");
    for (seq, t) in pair.seen.lock().unwrap().iter() {
        assert_eq!(
            t, &runtime_thread,
            "sample {seq} handled off the runtime's thread"
        );
    }
    drop(pair);
    a.close().await;
    b.close().await;
    // The event-loop tasks see their participant's Stop and end.
    let deadline = Instant::now() + Duration::from_secs(5);
    while tokio::runtime::Handle::current()
        .metrics()
        .num_alive_tasks()
        > tasks_before
    {
        assert!(Instant::now() < deadline, "a task outlived its node");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// Under a flood the loop leaves the runtime's thread for one of its own, so receiving
/// cannot starve the node's loop; once it is quiet again it comes back.
#[tokio::test]
async fn event_loop_leaves_the_runtime_under_a_flood_and_comes_back() {
    use ratbot_node::event_loop::FLOOD_THREAD_NAME;
    use std::sync::{
        Arc, Mutex,
        atomic::{AtomicBool, Ordering},
    };
    require_netns();
    let thread = || std::thread::current().name().unwrap_or("").to_string();
    let runtime_thread = thread();
    let mut b = node("flooded", domains::PUBSUB_EVENT_LOOP_FLOOD);
    let seen: Arc<Mutex<Vec<String>>> = Arc::default();
    let log = Arc::clone(&seen);
    let _listener = b
        .subscription_typed::<Good>("/flood", good_type(), qos::sensor_data())
        .unwrap()
        .listen(move |_m: Good, _| log.lock().unwrap().push(thread()));
    all_loops_on_their_runtime().await;

    // The flooder: its own runtime, thread and participant.
    let flooding = Arc::new(AtomicBool::new(true));
    let go_on = Arc::clone(&flooding);
    let flooder = std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .expect("runtime");
        rt.block_on(async move {
            let mut dds = DdsConfig::with_domain(domains::PUBSUB_EVENT_LOOP_FLOOD).unwrap();
            dds.event_loop = EventLoopPlace::Thread;
            let mut a = NodeBuilder::new("flooder").dds(dds).build().expect("node");
            let p = a
                .publisher_typed::<Good>("/flood", good_type(), qos::sensor_data())
                .unwrap();
            let mut seq = 0u64;
            let mut send = |text: &str| {
                let _ = p.publish(Good::new(seq, text));
                seq += 1;
            };
            while go_on.load(Ordering::Relaxed) {
                for _ in 0..100 {
                    send("flood");
                }
                tokio::task::yield_now().await;
            }
            // A trickle, to see where samples are handled once it is quiet.
            for _ in 0..200 {
                send("trickle");
                tokio::time::sleep(Duration::from_millis(50)).await;
            }
            a.close().await;
        });
    });

    let deadline = Instant::now() + DISCOVERY_TIMEOUT;
    while threads_named(FLOOD_THREAD_NAME) == 0 {
        assert!(
            Instant::now() < deadline,
            "the loop stayed on the runtime's thread through the flood ({} samples)",
            seen.lock().unwrap().len()
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let during = seen.lock().unwrap().len();
    tokio::time::sleep(Duration::from_millis(500)).await;
    assert!(
        seen.lock().unwrap().len() > during,
        "nothing was handled on the loop's own thread"
    );
    assert!(
        seen.lock()
            .unwrap()
            .iter()
            .any(|t| t.as_str() == FLOOD_THREAD_NAME),
        "no sample handled on {FLOOD_THREAD_NAME:?}"
    );
    flooding.store(false, Ordering::Relaxed);

    let deadline = Instant::now() + Duration::from_secs(8);
    while threads_named(FLOOD_THREAD_NAME) > 0 {
        assert!(Instant::now() < deadline, "the loop did not come back");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let back = seen.lock().unwrap().len();
    let deadline = Instant::now() + Duration::from_secs(5);
    while seen.lock().unwrap().len() < back + 5 {
        assert!(
            Instant::now() < deadline,
            "nothing handled after the return"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let after: Vec<String> = seen.lock().unwrap()[back..].to_vec();
    assert!(
        after.iter().all(|t| *t == runtime_thread),
        "handled after the return on {after:?}, not {runtime_thread:?}"
    );
    flooder.join().expect("flooder");
}
