//! `ratbot_node::malloc::one_arena` keeps every thread of a process in one malloc arena.
//! A test binary of its own with no harness (`harness = false` in Cargo.toml): libtest
//! runs each test on a thread of its own, which would already have an arena.

#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn main() {
    use std::sync::{Arc, Barrier};

    if std::env::var_os("MALLOC_ARENA_MAX").is_some() {
        println!("malloc_arena: skipped, MALLOC_ARENA_MAX is set in the environment");
        return;
    }
    ratbot_node::malloc::one_arena();
    // Four threads that each allocate and then wait for the others, so that all four
    // would hold an arena of their own at once under glibc's default.
    let threads = 4;
    let all_allocated = Arc::new(Barrier::new(threads + 1));
    let done = Arc::new(Barrier::new(threads + 1));
    let handles: Vec<_> = (0..threads)
        .map(|i| {
            let (all_allocated, done) = (all_allocated.clone(), done.clone());
            std::thread::spawn(move || {
                let held: Vec<Vec<u8>> = (0..100).map(|n| vec![i as u8; 64 + n]).collect();
                all_allocated.wait();
                done.wait();
                std::hint::black_box(held);
            })
        })
        .collect();
    all_allocated.wait();
    let arenas = arenas();
    done.wait();
    for h in handles {
        h.join().expect("an allocating thread panicked");
    }
    assert_eq!(
        arenas, 1,
        "{threads} threads allocating: {arenas} malloc arenas, want 1"
    );
    println!("malloc_arena: {threads} threads allocating at once share {arenas} arena");
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn main() {
    println!("malloc_arena: skipped, not glibc");
}

/// The arenas glibc's `malloc_info` reports: its XML has a `<heap nr="N">` for each.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn arenas() -> usize {
    use std::os::fd::IntoRawFd;

    let path = std::env::temp_dir().join(format!("ratbot-malloc-info-{}", std::process::id()));
    let fd = std::fs::File::create(&path)
        .expect("create the malloc_info file")
        .into_raw_fd();
    // SAFETY: `fd` is ours; fdopen takes it over and fclose closes it.
    unsafe {
        let stream = libc::fdopen(fd, c"w".as_ptr());
        assert!(!stream.is_null(), "fdopen the malloc_info file");
        assert_eq!(libc::malloc_info(0, stream), 0, "malloc_info");
        libc::fclose(stream);
    }
    let xml = std::fs::read_to_string(&path).expect("read the malloc_info file");
    let _ = std::fs::remove_file(&path);
    xml.matches("<heap nr=").count()
}
