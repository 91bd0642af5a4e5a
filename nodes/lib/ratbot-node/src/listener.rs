//! A subscription handled on the thread that received its samples, as a DDS listener.
//!
//! A [`TypedSubscription`] read by a task costs a hand-off per sample: rustdds's
//! event-loop thread stores the sample and wakes the task, which writes tokio's eventfd
//! and wakes the node's thread (often on the other, idle, CPU). A [`Listener`] gives the
//! subscription a waker that runs the handler right there, on the event-loop thread, so a
//! node that answers each sample at once (a ping's echo) has no hand-off at all; Cyclone
//! DDS's listeners (`ddsperf pong`) work the same way.
//!
//! The handler holds up the whole participant's DDS traffic while it runs: it must be
//! short and must never block (no locks held by slow code, no I/O but a publish). A
//! publish from it is fine: a small sample is sent from this thread (rustdds patch 16),
//! anything else is queued for the event loop. Do not publish on a reliable topic whose
//! send window can fill (KeepAll), since the write would wait for acknowledgements that
//! this same thread has to process.

use std::{
    panic::{AssertUnwindSafe, catch_unwind},
    pin::pin,
    sync::Arc,
    task::{Context, Poll, Wake, Waker},
};

use futures::Stream;
use ros2_client::MessageInfo;
use serde::de::DeserializeOwned;

use crate::{exclusive::Exclusive, pubsub::TypedSubscription};

type Handler<M> = Box<dyn FnMut(M, MessageInfo) + Send>;

/// Runs a handler for every good sample of a subscription on the thread that received
/// it (module docs). Dropping it drops the subscription.
pub struct Listener<M: DeserializeOwned + 'static> {
    inner: Arc<Inner<M>>,
}

struct Inner<M: DeserializeOwned + 'static> {
    state: Exclusive<State<M>>,
}

struct State<M: DeserializeOwned + 'static> {
    /// `None` once the [`Listener`] is dropped.
    subscription: Option<TypedSubscription<M>>,
    handler: Handler<M>,
    panics: u64,
}

impl<M: DeserializeOwned + Send + 'static> TypedSubscription<M> {
    /// Hands every good sample, from now on and any already waiting, to `handler` on the
    /// thread that received it (module docs). Undecodable and oversized samples are
    /// counted and skipped as for [`Self::recv`]; a handler that panics is logged and
    /// called again for the next sample.
    pub fn listen(self, handler: impl FnMut(M, MessageInfo) + Send + 'static) -> Listener<M> {
        let inner = Arc::new(Inner {
            state: Exclusive::new(State {
                subscription: Some(self),
                handler: Box::new(handler),
                panics: 0,
            }),
        });
        // Takes what is queued and leaves the waker with the reader.
        Inner::run(&inner);
        Listener { inner }
    }
}

impl<M: DeserializeOwned + Send + 'static> Listener<M> {
    /// [`TypedSubscription::bad_samples`] of the subscription.
    pub fn bad_samples(&self) -> u64 {
        self.with_subscription(TypedSubscription::bad_samples)
    }

    /// How many times the handler panicked.
    pub fn handler_panics(&self) -> u64 {
        self.inner.state.lock().panics
    }

    /// The ROS topic name.
    pub fn topic(&self) -> String {
        self.with_subscription(|s| s.topic().to_string())
    }

    fn with_subscription<T: Default>(&self, f: impl FnOnce(&TypedSubscription<M>) -> T) -> T {
        self.inner
            .state
            .lock()
            .subscription
            .as_ref()
            .map(f)
            .unwrap_or_default()
    }
}

impl<M: DeserializeOwned + 'static> Drop for Listener<M> {
    fn drop(&mut self) {
        // The reader still holds our waker until rustdds drops it; without the
        // subscription a wake-up does nothing.
        let subscription = self.inner.state.lock().subscription.take();
        drop(subscription);
    }
}

impl<M: DeserializeOwned + Send + 'static> Wake for Inner<M> {
    fn wake(self: Arc<Self>) {
        Self::run(&self);
    }

    fn wake_by_ref(self: &Arc<Self>) {
        Self::run(self);
    }
}

impl<M: DeserializeOwned + Send + 'static> Inner<M> {
    fn run(this: &Arc<Self>) {
        this.state.run(|state| state.drain(this));
    }
}

impl<M: DeserializeOwned + Send + 'static> State<M> {
    /// Handles every waiting sample and leaves a waker with the reader (the stream
    /// stores it when it finds nothing, then looks once more).
    fn drain(&mut self, inner: &Arc<Inner<M>>) {
        let State {
            subscription,
            handler,
            panics,
        } = self;
        let Some(subscription) = subscription.as_ref() else {
            return;
        };
        let waker = Waker::from(Arc::clone(inner));
        let mut cx = Context::from_waker(&waker);
        let mut stream = pin!(subscription.stream());
        while let Poll::Ready(Some((msg, info))) = stream.as_mut().poll_next(&mut cx) {
            // A panic must not unwind into rustdds's event loop, which would stop it.
            if catch_unwind(AssertUnwindSafe(|| handler(msg, info))).is_err() {
                *panics += 1;
                tracing::error!(
                    topic = %subscription.topic(),
                    panics = *panics,
                    "listener handler panicked; the sample is dropped"
                );
            }
        }
    }
}
