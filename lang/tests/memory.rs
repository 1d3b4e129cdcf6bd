//! A mission checked a task at a time (`wmm check` above `BY_TASKS_ABOVE`) holds only its
//! states' names and the transitions' graph: its peak heap, beyond the source, grows by a few
//! bytes per line, not by the syntax tree's hundreds. Counted by a global allocator wrapper
//! (deterministic: not a timing).

// A counting global allocator needs `unsafe impl GlobalAlloc`; it only forwards to `System`.
#![allow(unsafe_code)]

use std::{
    alloc::{GlobalAlloc, Layout, System},
    cell::Cell,
};

#[path = "../benches/common/mod.rs"]
mod common;

struct Counting;

thread_local! {
    /// This thread's live heap bytes and their peak (the harness's other threads do not
    /// count).
    static LIVE: Cell<(isize, isize)> = const { Cell::new((0, 0)) };
}

fn grow(by: isize) {
    // `try_with`: the thread's own teardown allocates after its locals are gone.
    let _ = LIVE.try_with(|c| {
        let (live, peak) = c.get();
        let live = live + by;
        c.set((live, peak.max(live)));
    });
}

// SAFETY: every call is forwarded unchanged to the system allocator.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        grow(layout.size() as isize);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        grow(-(layout.size() as isize));
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        grow(new_size as isize - layout.size() as isize);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The peak heap `f` needs above what was live when it began, bytes.
fn peak_of(f: impl FnOnce()) -> isize {
    let start = LIVE.with(|c| {
        let (live, _) = c.get();
        c.set((live, live));
        live
    });
    f();
    LIVE.with(|c| c.get().1) - start
}

#[test]
fn checking_a_task_at_a_time_holds_a_few_bytes_per_line() {
    let mut per_line = Vec::new();
    for lines in [20_000, 200_000] {
        let src = common::mission(lines);
        let whole = peak_of(|| {
            let c = wmm_lang::check(&src, &[]);
            assert!(!c.has_errors());
        });
        let by_tasks = peak_of(|| {
            let mut exists = |_: &str| true;
            let r = wmm_lang::check_by_tasks(&src, &[]).finish(&mut wmm_lang::facts::Facts {
                robot: None,
                scene: None,
                exists: &mut exists,
            });
            assert!(r.diagnostics.is_empty(), "{:?}", r.diagnostics.first());
            assert_eq!(r.outline.map(|o| o.1), Some((lines - 16) / 8));
        });
        let (w, b) = (whole as f64 / lines as f64, by_tasks as f64 / lines as f64);
        // Measured: 395 and 35.5 B/line at 20 k lines, 390 and 30.1 at 200 k.
        // The syntax tree is hundreds of bytes a line; the states and the graph tens.
        assert!(w > 200.0, "{w}");
        assert!(b < 50.0, "{b} bytes per line");
        per_line.push(b);
    }
    // Not growing faster than the lines (the hash tables double: within a factor 2).
    assert!(per_line[1] < 2.0 * per_line[0], "{per_line:?}");
}
