//! State that a wake-up from any thread works on, one thread at a time, without ever
//! waiting for another: the scheme behind [`Listener`](crate::Listener) and
//! [`inline`](crate::inline) tasks, whose wakers run on whichever thread wakes them.

use std::sync::{
    Mutex, MutexGuard, TryLockError,
    atomic::{AtomicBool, Ordering},
};

pub(crate) struct Exclusive<S> {
    state: Mutex<S>,
    /// Set by every wake-up; whoever holds `state` steps until it stays clear, so a
    /// wake-up that finds the lock taken is never lost.
    pending: AtomicBool,
}

impl<S> Exclusive<S> {
    pub(crate) fn new(state: S) -> Self {
        Self {
            state: Mutex::new(state),
            pending: AtomicBool::new(false),
        }
    }

    /// Runs `step` on the state for this wake-up and for every one that comes in
    /// meanwhile; if another thread holds the state, leaves this wake-up to it.
    pub(crate) fn run(&self, mut step: impl FnMut(&mut S)) {
        self.pending.store(true, Ordering::SeqCst);
        loop {
            let mut state = match self.state.try_lock() {
                Ok(state) => state,
                Err(TryLockError::Poisoned(p)) => p.into_inner(),
                // The holder sees `pending` before it lets go.
                Err(TryLockError::WouldBlock) => return,
            };
            while self.pending.swap(false, Ordering::SeqCst) {
                step(&mut state);
            }
            drop(state);
            if !self.pending.load(Ordering::SeqCst) {
                return;
            }
        }
    }

    /// The state, waiting for a step under way (never from inside a step).
    pub(crate) fn lock(&self) -> MutexGuard<'_, S> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The state, or `None` while a step holds it.
    pub(crate) fn try_lock(&self) -> Option<MutexGuard<'_, S>> {
        match self.state.try_lock() {
            Ok(state) => Some(state),
            Err(TryLockError::Poisoned(p)) => Some(p.into_inner()),
            Err(TryLockError::WouldBlock) => None,
        }
    }
}
