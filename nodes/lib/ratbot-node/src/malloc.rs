//! One malloc arena for the whole node process.
//!
//! glibc gives each thread that allocates an arena of its own, up to eight per core, and
//! every arena keeps the pages it has touched. In a node that is rustdds's discovery
//! thread (and its event-loop thread where it has one) at about 2 MB of resident memory
//! apiece: `ratbot-gait` at 200 Hz peaked at 19.3-19.5 MB RSS with glibc's default and at
//! 15.4-16.3 MB with one arena (`MALLOC_ARENA_MAX=1`, next to `ratbot-spine`, `VmHWM`
//! after 5 s, 2026-12-24; ratbot-node's README). A node's threads rarely
//! allocate at the same moment, and most small allocations come from the thread's cache
//! without taking the arena's lock, so sharing one arena costs no measurable CPU.

/// Limits the process to one malloc arena, unless `MALLOC_ARENA_MAX` in the environment
/// already chose (glibc reads it at start-up). Call it before the node starts threads:
/// a thread that already has an arena keeps it. Does nothing outside glibc.
pub fn one_arena() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    if std::env::var_os("MALLOC_ARENA_MAX").is_none() {
        // SAFETY: sets one allocator parameter; glibc takes the allocator's own lock.
        unsafe {
            libc::mallopt(libc::M_ARENA_MAX, 1);
        }
    }
}
