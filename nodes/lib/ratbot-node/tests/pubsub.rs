//! DDS tests: run only inside `launch-scripts/netns-run` (see `ratbot_node::testing`).
//! Each test uses its own ROS domain id so parallel tests do not see each other.

use std::time::{Duration, Instant};

use ratbot_node::testing::domains;
use ratbot_node::{
    DdsConfig, NodeBuilder, ParamDecl, ParameterValue, qos,
    ros2_client::{
        Name, ServiceMapping, ServiceTypeName,
        parameters::raw,
        rcl_interfaces::{
            GetParametersRequest, GetParametersResponse, SetParametersRequest,
            SetParametersResponse,
        },
    },
    testing::require_netns,
};
use serde::{Deserialize, Serialize};

mod common;
use common::{DISCOVERY_TIMEOUT, Good, ListeningEcho, good_type, node, node_on_dds_thread};

/// Publishes `make(i)` every 50 ms until the subscription yields one, or times out.
async fn publish_until_received<P: Serialize, S: for<'de> Deserialize<'de> + 'static>(
    p: &ratbot_node::TypedPublisher<P>,
    s: &ratbot_node::TypedSubscription<S>,
    mut make: impl FnMut(u64) -> P,
) -> S {
    let deadline = Instant::now() + DISCOVERY_TIMEOUT;
    let mut i = 0;
    loop {
        p.publish(make(i)).expect("publish");
        i += 1;
        if let Ok((m, _)) = tokio::time::timeout(Duration::from_millis(50), s.recv()).await {
            return m;
        }
        assert!(
            Instant::now() < deadline,
            "no message within {DISCOVERY_TIMEOUT:?}"
        );
    }
}

fn now_ns(t0: Instant) -> u64 {
    t0.elapsed().as_nanos() as u64
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn publish_subscribe_between_contexts() {
    require_netns();
    let mut a = node("talker", domains::PUBSUB_BETWEEN_CONTEXTS);
    let mut b = node("listener", domains::PUBSUB_BETWEEN_CONTEXTS);
    let p = a
        .publisher_typed::<Good>("/chatter", good_type(), qos::reliable())
        .unwrap();
    let s = b
        .subscription_typed::<Good>("/chatter", good_type(), qos::reliable())
        .unwrap();
    let t0 = Instant::now();
    let first = publish_until_received(&p, &s, |i| Good {
        seq: i,
        sent_ns: 0,
        text: "hello".into(),
    })
    .await;
    assert_eq!(first.text, "hello");

    // Latency sample: 200 messages at 200 Hz, reliable, same host, multi-thread runtime.
    while s.try_recv().is_some() {}
    let mut lat = Vec::new();
    for seq in 0..200u64 {
        p.publish(Good {
            seq,
            sent_ns: now_ns(t0),
            text: "x".into(),
        })
        .unwrap();
        let (m, _) = tokio::time::timeout(Duration::from_secs(2), s.recv())
            .await
            .expect("message lost on reliable topic");
        assert_eq!(m.seq, seq);
        lat.push(now_ns(t0) - m.sent_ns);
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    lat.sort_unstable();
    eprintln!(
        "pub->sub latency (multi_thread tokio): p50 {} us, p99 {} us, max {} us",
        lat[100] / 1000,
        lat[198] / 1000,
        lat[199] / 1000
    );
    assert_eq!(s.bad_samples(), 0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn subscription_survives_garbage() {
    require_netns();
    let mut good_node = node("good_pub", domains::PUBSUB_GARBAGE);
    let mut bad_node = node("bad_pub", domains::PUBSUB_GARBAGE);
    let mut sub_node = node("sub", domains::PUBSUB_GARBAGE);
    let s = sub_node
        .subscription_typed::<Good>("/mixed", good_type(), qos::reliable())
        .unwrap();
    // Same topic and type name, but a one-byte payload that cannot decode as `Good`.
    let bad = bad_node
        .publisher_typed::<u8>("/mixed", good_type(), qos::reliable())
        .unwrap();
    let good = good_node
        .publisher_typed::<Good>("/mixed", good_type(), qos::reliable())
        .unwrap();

    // Keep sending garbage until the subscriber has counted some.
    let deadline = Instant::now() + DISCOVERY_TIMEOUT;
    while s.bad_samples() == 0 {
        bad.publish(7).unwrap();
        let _ = tokio::time::timeout(Duration::from_millis(50), s.recv()).await;
        assert!(Instant::now() < deadline, "garbage never arrived");
    }
    for _ in 0..20 {
        bad.publish(9).unwrap();
    }
    let m = publish_until_received(&good, &s, |i| Good {
        seq: i,
        sent_ns: 0,
        text: "after garbage".into(),
    })
    .await;
    assert_eq!(m.text, "after garbage");
    assert!(s.bad_samples() >= 1);
    // And the stream keeps going.
    let m2 = publish_until_received(&good, &s, |i| Good {
        seq: 1000 + i,
        sent_ns: 0,
        text: "still alive".into(),
    })
    .await;
    assert!(m2.seq >= 1000 || m2.text == "after garbage");
}

fn double(name: &str, v: f64) -> raw::Parameter {
    raw::Parameter {
        name: name.into(),
        value: ParameterValue::Double(v).into(),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn set_parameter_via_service() {
    require_netns();
    let server = NodeBuilder::new("gaitnode")
        .namespace("/ratbot")
        .dds(DdsConfig::with_domain(domains::PUBSUB_PARAM_SERVICE).unwrap())
        .param(
            ParamDecl::double("step_height", 0.02)
                .range(0.0, 0.1)
                .description("foot lift in m"),
        )
        .param(ParamDecl::integer("mode", 1).int_range(0, 3))
        .build()
        .unwrap();
    let mut changes = server.params().subscribe();
    let mut cli = node("param_cli", domains::PUBSUB_PARAM_SERVICE);

    // As `ros2 param set /ratbot/gaitnode step_height 0.05` does.
    let svc_qos = qos::reliable();
    let client = cli
        .ros_node()
        .create_client::<SetParametersRequest, SetParametersResponse>(
            ServiceMapping::Enhanced,
            &Name::new("/ratbot/gaitnode", "set_parameters").unwrap(),
            &ServiceTypeName::new("rcl_interfaces", "SetParameters"),
            svc_qos.clone(),
            svc_qos.clone(),
        )
        .unwrap();
    let get = cli
        .ros_node()
        .create_client::<GetParametersRequest, GetParametersResponse>(
            ServiceMapping::Enhanced,
            &Name::new("/ratbot/gaitnode", "get_parameters").unwrap(),
            &ServiceTypeName::new("rcl_interfaces", "GetParameters"),
            svc_qos.clone(),
            svc_qos,
        )
        .unwrap();

    // No `wait_for_service`: ros2-client 0.12 can miss the match and wait forever.
    let call = |params: Vec<raw::Parameter>| {
        let client = &client;
        async move {
            // A request sent before the server's reader matched the client is lost.
            // Sets are idempotent: ask until answered.
            let deadline = tokio::time::Instant::now() + DISCOVERY_TIMEOUT;
            while tokio::time::Instant::now() < deadline {
                let req = SetParametersRequest {
                    parameter: params.clone(),
                };
                if let Ok(r) =
                    tokio::time::timeout(Duration::from_secs(2), client.async_call_service(req))
                        .await
                {
                    return r.expect("service call failed");
                }
            }
            panic!("set_parameters: no answer within {DISCOVERY_TIMEOUT:?}")
        }
    };

    let ok = call(vec![double("step_height", 0.05)]).await;
    assert_eq!(ok.results.len(), 1);
    assert!(ok.results[0].successful, "{:?}", ok.results[0]);
    let ch = tokio::time::timeout(Duration::from_secs(5), changes.recv())
        .await
        .expect("no change notification")
        .unwrap();
    assert_eq!(ch.name, "step_height");
    assert_eq!(ch.value, ParameterValue::Double(0.05));
    assert_eq!(server.params().get_f64("step_height"), Some(0.05));

    // Out of range: rejected with a reason, value unchanged, no notification.
    let bad = call(vec![double("step_height", 0.5)]).await;
    assert!(!bad.results[0].successful);
    assert!(
        bad.results[0].reason.contains("outside"),
        "{}",
        bad.results[0].reason
    );
    // Wrong type (integer for a double), and undeclared name.
    let bad_type = call(vec![raw::Parameter {
        name: "step_height".into(),
        value: ParameterValue::Integer(1).into(),
    }])
    .await;
    assert!(!bad_type.results[0].successful);
    let undeclared = call(vec![double("nope", 1.0)]).await;
    assert!(!undeclared.results[0].successful);
    assert!(changes.try_recv().is_err(), "rejected sets must not notify");
    assert_eq!(server.params().get_f64("step_height"), Some(0.05));

    let got = tokio::time::timeout(
        Duration::from_secs(10),
        get.async_call_service(GetParametersRequest {
            names: vec!["step_height".into(), "mode".into()],
        }),
    )
    .await
    .expect("get timed out")
    .expect("get failed");
    assert_eq!(got.values.len(), 2);
    assert_eq!(got.values[0].double_value, 0.05);
    assert_eq!(got.values[1].int_value, 1);
}

/// A listener runs its handler on rustdds's event-loop thread, can publish from it, keeps
/// going after a handler panic, and stops when dropped.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn listener_handles_samples_on_the_dds_thread() {
    require_netns();
    let mut a = node("listener_talker", domains::PUBSUB_LISTENER);
    let mut b = node_on_dds_thread("listener_echo", domains::PUBSUB_LISTENER);
    let pair = ListeningEcho::new(&mut a, &mut b, "listener", |m| {
        assert_ne!(m.text, "panic", "a handler panic on purpose")
    });
    let (p, echoes, seen, listener) = (&pair.to, &pair.echoes, &pair.seen, &pair.listener);
    let count = |seen: &common::Seen| seen.lock().unwrap().len();
    pair.connect().await;

    for seq in 1000..1100u64 {
        let text = if seq == 1010 { "panic" } else { "x" };
        p.publish(Good {
            seq,
            sent_ns: 0,
            text: text.into(),
        })
        .unwrap();
        tokio::time::sleep(Duration::from_millis(2)).await;
    }
    let deadline = Instant::now() + Duration::from_secs(10);
    while count(seen) < 100 {
        assert!(
            Instant::now() < deadline,
            "{} of 100 samples reached the listener",
            count(seen)
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let got = seen.lock().unwrap().clone();
    let seqs: Vec<u64> = got.iter().map(|(s, _)| *s).collect();
    assert_eq!(
        seqs,
        (1000..1100).collect::<Vec<_>>(),
        "in order, each once"
    );
    for (seq, thread) in &got {
        assert!(
            thread.starts_with("RustDDS Participant"),
            "sample {seq} handled on thread {thread:?}, not rustdds's event loop"
        );
    }
    assert_eq!(listener.handler_panics(), 1);
    // 99 echoes: the one that panicked was not echoed.
    let mut echoed = 0;
    while echoed < 99 {
        tokio::time::timeout(Duration::from_secs(5), echoes.recv())
            .await
            .unwrap_or_else(|_| panic!("{echoed} of 99 echoes came back"));
        echoed += 1;
    }

    let ListeningEcho {
        to: p,
        seen,
        listener,
        ..
    } = pair;
    drop(listener);
    for seq in 2000..2010u64 {
        p.publish(Good {
            seq,
            sent_ns: 0,
            text: "after drop".into(),
        })
        .unwrap();
    }
    tokio::time::sleep(Duration::from_millis(500)).await;
    assert_eq!(count(&seen), 100, "handled after the listener was dropped");
}

/// An inline task is polled where it is woken: after a timer on the runtime's thread,
/// after a sample on rustdds's event-loop thread (no hand-off); it publishes from there,
/// uses the runtime's context, and gives its output, its panic or its abort to its handle.
#[tokio::test]
async fn inline_task_runs_where_it_is_woken() {
    use ratbot_node::{InlineError, inline};
    require_netns();
    let thread = || std::thread::current().name().unwrap_or("").to_string();
    let runtime_thread = thread();
    let mut a = node("inline_talker", domains::PUBSUB_INLINE);
    let mut b = node_on_dds_thread("inline_echo", domains::PUBSUB_INLINE);
    let p = a
        .publisher_typed::<Good>("/to_inline", good_type(), qos::reliable())
        .unwrap();
    let echoes = a
        .subscription_typed::<Good>("/from_inline", good_type(), qos::reliable())
        .unwrap();
    let echo = b
        .publisher_typed::<Good>("/from_inline", good_type(), qos::reliable())
        .unwrap();
    let sub = b
        .subscription_typed::<Good>("/to_inline", good_type(), qos::reliable())
        .unwrap();
    let first = publish_until_received(&p, &sub, |i| Good {
        seq: i,
        sent_ns: 0,
        text: "hello".into(),
    })
    .await;
    assert_eq!(first.text, "hello");
    let back = publish_until_received(&echo, &echoes, |i| Good {
        seq: i,
        sent_ns: 0,
        text: "back".into(),
    })
    .await;
    assert_eq!(back.text, "back");
    tokio::time::sleep(Duration::from_millis(200)).await;
    while sub.try_recv().is_some() {}
    while echoes.try_recv().is_some() {}

    let (ready_tx, ready) = tokio::sync::oneshot::channel();
    let task = inline::spawn(async move {
        tokio::time::sleep(Duration::from_millis(10)).await;
        let after_timer = thread();
        let _ = ready_tx.send(());
        let mut seen = Vec::new();
        while seen.len() < 100 {
            let (m, _) = sub.recv().await;
            seen.push((m.seq, thread()));
            echo.publish(m).expect("publish from the inline task");
        }
        // The runtime's context: a task spawned from here runs on the runtime.
        let spawned = tokio::spawn(async move { thread() }).await.expect("join");
        (after_timer, seen, spawned)
    });
    ready.await.expect("the inline task went past its timer");
    // Read the echoes as they come: an unread subscription keeps only its latest ones.
    let collector = tokio::spawn(async move {
        let mut got = Vec::new();
        while got.len() < 100 {
            match tokio::time::timeout(Duration::from_secs(5), echoes.recv()).await {
                Ok((m, _)) => got.push(m.seq),
                Err(_) => break,
            }
        }
        got
    });
    for seq in 1000..1100u64 {
        p.publish(Good {
            seq,
            sent_ns: 0,
            text: "x".into(),
        })
        .unwrap();
        tokio::time::sleep(Duration::from_millis(2)).await;
    }
    let (after_timer, seen, spawned) = tokio::time::timeout(Duration::from_secs(10), task)
        .await
        .expect("the inline task did not see 100 samples in 10 s")
        .expect("the inline task failed");
    assert_eq!(
        after_timer, runtime_thread,
        "a timer wakes it on the runtime's thread"
    );
    assert_eq!(spawned, runtime_thread);
    let seqs: Vec<u64> = seen.iter().map(|(s, _)| *s).collect();
    assert_eq!(
        seqs,
        (1000..1100).collect::<Vec<_>>(),
        "in order, each once"
    );
    for (seq, thread) in &seen {
        assert!(
            thread.starts_with("RustDDS Participant"),
            "sample {seq} handled on thread {thread:?}, not rustdds's event loop"
        );
    }
    let echoed = collector.await.expect("echo collector");
    assert_eq!(
        echoed,
        (1000..1100).collect::<Vec<_>>(),
        "every echo, in order"
    );

    let panicking = inline::spawn(async {
        tokio::time::sleep(Duration::from_millis(5)).await;
        panic!("an inline task panic on purpose");
    });
    assert_eq!(panicking.await.err(), Some(InlineError::Panicked));
    let forever = inline::spawn(std::future::pending::<()>());
    assert!(!forever.is_finished());
    forever.abort();
    assert!(forever.is_finished());
    assert_eq!(forever.await.err(), Some(InlineError::Aborted));
    assert_eq!(
        inline::spawn(async { 7 }).await,
        Ok(7),
        "ready at the first poll"
    );
    // A task that aborts itself mid-poll neither deadlocks nor runs on.
    type Slot = std::sync::Arc<std::sync::Mutex<Option<ratbot_node::InlineTask<()>>>>;
    let slot: Slot = Slot::default();
    let its_slot = std::sync::Arc::clone(&slot);
    let suicidal = inline::spawn(async move {
        tokio::time::sleep(Duration::from_millis(5)).await;
        if let Some(me) = its_slot.lock().unwrap().as_ref() {
            me.abort();
        }
        tokio::time::sleep(Duration::from_millis(5)).await;
        panic!("ran on after aborting itself");
    });
    *slot.lock().unwrap() = Some(suicidal);
    tokio::time::sleep(Duration::from_millis(100)).await;
    let suicidal = slot.lock().unwrap().take().expect("handle");
    assert!(suicidal.is_finished());
    assert_eq!(suicidal.await.err(), Some(InlineError::Aborted));
}

/// Two topics published in one `coalesce` a cycle reach a rustdds reader in one
/// datagram (rustdds patch 22's test shows that they share it): every sample of both
/// arrives, decoded, in order.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn coalesced_topics_all_arrive_in_order() {
    require_netns();
    let mut a = node("coalescing_talker", domains::PUBSUB_COALESCED);
    let mut b = node("coalesced_listener", domains::PUBSUB_COALESCED);
    let pa = a
        .publisher_typed::<Good>("/first", good_type(), qos::reliable())
        .unwrap();
    let pb = a
        .publisher_typed::<Good>("/second", good_type(), qos::reliable())
        .unwrap();
    let sa = b
        .subscription_typed::<Good>("/first", good_type(), qos::reliable())
        .unwrap();
    let sb = b
        .subscription_typed::<Good>("/second", good_type(), qos::reliable())
        .unwrap();
    let hello = |i| Good {
        seq: i,
        sent_ns: 0,
        text: "hello".into(),
    };
    publish_until_received(&pa, &sa, hello).await;
    publish_until_received(&pb, &sb, hello).await;
    // Let the repair of anything sent before the match settle, then drain.
    tokio::time::sleep(Duration::from_millis(200)).await;
    while sa.try_recv().is_some() {}
    while sb.try_recv().is_some() {}

    const CYCLES: u64 = 100;
    for seq in 0..CYCLES {
        ratbot_node::coalesce(|| {
            pa.publish(Good {
                seq,
                sent_ns: 1,
                text: "first".into(),
            })
            .unwrap();
            pb.publish(Good {
                seq,
                sent_ns: 2,
                text: "second".repeat(1 + seq as usize % 7),
            })
            .unwrap();
        });
        tokio::time::sleep(Duration::from_millis(2)).await;
    }
    for seq in 0..CYCLES {
        let (m, _) = tokio::time::timeout(Duration::from_secs(5), sa.recv())
            .await
            .expect("a /first sample");
        assert_eq!((m.seq, m.sent_ns, m.text.as_str()), (seq, 1, "first"));
        let (m, _) = tokio::time::timeout(Duration::from_secs(5), sb.recv())
            .await
            .expect("a /second sample");
        assert_eq!((m.seq, m.sent_ns), (seq, 2));
        assert_eq!(m.text, "second".repeat(1 + seq as usize % 7));
    }
}
