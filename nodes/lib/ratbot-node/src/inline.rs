//! A task polled on the thread that wakes it: an async loop with a listener's cost.
//!
//! A task on the node's tokio runtime that waits for a sample is woken by rustdds's
//! event-loop thread, which writes tokio's eventfd and wakes the node's thread (often on
//! the other, idle, CPU): a hand-off per sample. An [`InlineTask`] has no runtime of its
//! own: its waker polls it right where it is woken. A sample wakes it on the event-loop
//! thread, so a loop that answers each sample at once pays what a
//! [`Listener`](crate::Listener) pays; a timer, a signal or a channel wakes it on the
//! runtime's thread, as before. It is polled inside the runtime's context
//! (`Handle::enter`), so tokio's timers, channels and `tokio::spawn` work in it.
//!
//! While it runs on the event-loop thread it holds up the whole participant's DDS
//! traffic, as a listener handler does: every step between two `.await`s must be short
//! and must never block (no blocking I/O, no locks held by slow code, no publish on a
//! reliable KeepAll topic whose window can fill, since its acknowledgements need this
//! same thread), and it must not spin on `tokio::task::yield_now`, which re-polls at
//! once outside a runtime thread.

use std::{
    future::Future,
    panic::{AssertUnwindSafe, catch_unwind},
    pin::Pin,
    sync::{
        Arc,
        atomic::{AtomicBool, Ordering},
    },
    task::{Context, Poll, Wake, Waker},
};

use tokio::{runtime::Handle, sync::oneshot};

use crate::exclusive::Exclusive;

type BoxedTask = Pin<Box<dyn Future<Output = ()> + Send>>;

/// How an [`InlineTask`] ended without its output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum InlineError {
    #[error("inline task panicked")]
    Panicked,
    #[error("inline task was aborted")]
    Aborted,
}

/// Starts `future` as an inline task (module docs) and polls it once on this thread.
/// Like `tokio::spawn`, it must be called from within a tokio runtime; dropping the
/// handle detaches the task, [`InlineTask::abort`] drops it.
///
/// # Panics
///
/// Outside a tokio runtime.
pub fn spawn<F>(future: F) -> InlineTask<F::Output>
where
    F: Future + Send + 'static,
    F::Output: Send + 'static,
{
    let (tx, output) = oneshot::channel();
    let task: BoxedTask = Box::pin(async move {
        let out = future.await;
        let _ = tx.send(out); // nobody waiting is fine: the task was detached
    });
    let inner = Arc::new(Inner {
        state: Exclusive::new(State {
            task: Some(task),
            ended: None,
        }),
        aborted: AtomicBool::new(false),
        runtime: Handle::current(),
    });
    Inner::run(&inner);
    InlineTask { inner, output }
}

/// The handle of an inline task: awaiting it gives the task's output.
pub struct InlineTask<T> {
    inner: Arc<Inner>,
    output: oneshot::Receiver<T>,
}

impl<T> InlineTask<T> {
    /// Drops the task's future: now, or when a poll under way ends (never waits for
    /// one, so the task may abort itself).
    pub fn abort(&self) {
        self.inner.aborted.store(true, Ordering::SeqCst);
        Inner::run(&self.inner);
    }

    /// Whether the task has ended (finished, panicked or aborted); not while it is
    /// being polled.
    pub fn is_finished(&self) -> bool {
        self.inner
            .state
            .try_lock()
            .is_some_and(|state| state.task.is_none())
    }
}

impl<T> Future for InlineTask<T> {
    type Output = Result<T, InlineError>;

    fn poll(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<Self::Output> {
        match Pin::new(&mut self.output).poll(cx) {
            Poll::Ready(Ok(out)) => Poll::Ready(Ok(out)),
            // The sender went with the future: it panicked or was aborted.
            Poll::Ready(Err(_)) => Poll::Ready(Err(self
                .inner
                .state
                .lock()
                .ended
                .unwrap_or(InlineError::Aborted))),
            Poll::Pending => Poll::Pending,
        }
    }
}

struct Inner {
    state: Exclusive<State>,
    /// Set by [`InlineTask::abort`]; the next poll drops the future instead.
    aborted: AtomicBool,
    runtime: Handle,
}

struct State {
    /// `None` once the task finished, panicked or was aborted.
    task: Option<BoxedTask>,
    ended: Option<InlineError>,
}

impl Wake for Inner {
    fn wake(self: Arc<Self>) {
        Self::run(&self);
    }

    fn wake_by_ref(self: &Arc<Self>) {
        Self::run(self);
    }
}

impl Inner {
    fn run(this: &Arc<Self>) {
        this.state.run(|state| state.poll_once(this));
    }
}

impl State {
    fn poll_once(&mut self, inner: &Arc<Inner>) {
        if inner.aborted.load(Ordering::SeqCst) && self.task.take().is_some() {
            self.ended = Some(InlineError::Aborted);
        }
        let Some(task) = self.task.as_mut() else {
            return;
        };
        let _context = inner.runtime.enter();
        let waker = Waker::from(Arc::clone(inner));
        let mut cx = Context::from_waker(&waker);
        // A panic must not unwind into whoever woke us: rustdds's event loop would stop.
        match catch_unwind(AssertUnwindSafe(|| task.as_mut().poll(&mut cx))) {
            Ok(Poll::Pending) => {}
            Ok(Poll::Ready(())) => self.task = None,
            Err(_) => {
                self.task = None;
                self.ended = Some(InlineError::Panicked);
                tracing::error!("inline task panicked; it is dropped");
            }
        }
    }
}
