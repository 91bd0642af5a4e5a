//! A node's entry point: its main future as a task on a current-thread runtime.
//!
//! `#[tokio::main(flavor = "current_thread")]` polls the main future in `block_on`. When a
//! task on the same thread wakes that future (the DDS event loop's task handing a reader
//! a sample, in every control node), tokio's scheduler first polls its driver once more
//! with a zero timeout (`has_pending_work` -> `park_yield`): one `epoll_wait` per sample
//! on top of the one that woke the thread. Woken as a task, the main loop goes into the
//! run queue and runs without it.

use std::future::Future;

/// Runs `main` to completion as a task on a new current-thread runtime (I/O and time
/// enabled), the thread's only long-running job besides the DDS event loop. Limits the
/// process to one malloc arena first ([`crate::malloc::one_arena`]).
///
/// A panic in `main` resumes on the caller's thread, so it ends the process as it would
/// in `block_on`. Like `#[tokio::main]`, this panics if the runtime cannot be built.
pub fn run<F>(main: F) -> F::Output
where
    F: Future + Send + 'static,
    F::Output: Send + 'static,
{
    crate::malloc::one_arena();
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("build the node's tokio runtime");
    run_on(&runtime, main)
}

/// [`run`] on a runtime the caller built (a benchmark comparing flavours; on a
/// multi-thread runtime `main` runs on one of its workers).
pub fn run_on<F>(runtime: &tokio::runtime::Runtime, main: F) -> F::Output
where
    F: Future + Send + 'static,
    F::Output: Send + 'static,
{
    runtime.block_on(async move {
        match tokio::spawn(main).await {
            Ok(out) => out,
            Err(e) if e.is_panic() => std::panic::resume_unwind(e.into_panic()),
            // Only a runtime shutting down cancels it, and this runtime lives until we return.
            Err(e) => unreachable!("the node's main task was cancelled: {e}"),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn main_runs_as_a_task_on_the_calling_thread() {
        let caller = std::thread::current().id();
        let (thread, in_task) =
            run(async move { (std::thread::current().id(), tokio::task::try_id().is_some()) });
        assert_eq!(thread, caller);
        assert!(in_task, "main must run as a spawned task, not in block_on");
    }

    #[test]
    fn a_panic_in_main_reaches_the_caller() {
        let caught = std::panic::catch_unwind(|| run(async { panic!("boom in main") }));
        let payload = caught.expect_err("the panic must come through");
        assert_eq!(payload.downcast_ref::<&str>(), Some(&"boom in main"));
    }
}
