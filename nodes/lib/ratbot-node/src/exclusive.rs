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

#[cfg(test)]
mod tests {
    use std::sync::{
        Arc, Barrier,
        atomic::{AtomicU64, Ordering},
    };

    use super::Exclusive;

    /// Every wake-up is followed by a step that sees it, though wake-ups race from many
    /// threads and none waits for another's step: in each round all threads wake it at
    /// once, and once all have returned, a step must have seen every wake-up.
    #[test]
    fn no_wake_up_is_lost() {
        const THREADS: usize = 4;
        const ROUNDS: usize = 2_000;
        struct State {
            seen: u64,
            inside: bool,
        }
        let ex = Arc::new(Exclusive::new(State {
            seen: 0,
            inside: false,
        }));
        let requested = Arc::new(AtomicU64::new(0));
        let barrier = Arc::new(Barrier::new(THREADS));
        let lost = Arc::new(AtomicU64::new(0));
        let threads: Vec<_> = (0..THREADS)
            .map(|i| {
                let (ex, requested, barrier, lost) = (
                    Arc::clone(&ex),
                    Arc::clone(&requested),
                    Arc::clone(&barrier),
                    Arc::clone(&lost),
                );
                std::thread::spawn(move || {
                    for _ in 0..ROUNDS {
                        barrier.wait();
                        requested.fetch_add(1, Ordering::SeqCst);
                        ex.run(|s| {
                            assert!(!s.inside, "two steps at once");
                            s.inside = true;
                            s.seen = requested.load(Ordering::SeqCst);
                            // Long enough that the other threads' wake-ups come in
                            // while this step holds the state.
                            for _ in 0..2_000 {
                                std::hint::spin_loop();
                            }
                            s.inside = false;
                        });
                        barrier.wait();
                        if i == 0 && ex.lock().seen != requested.load(Ordering::SeqCst) {
                            lost.fetch_add(1, Ordering::SeqCst);
                            // Catch up, so the next round starts even.
                            let n = requested.load(Ordering::SeqCst);
                            ex.lock().seen = n;
                        }
                    }
                })
            })
            .collect();
        for t in threads {
            t.join().expect("thread");
        }
        assert_eq!(
            lost.load(Ordering::SeqCst),
            0,
            "rounds whose last wake-up no step saw"
        );
    }
}
