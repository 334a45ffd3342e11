//! Contract: once its buffers have grown, a world step allocates nothing — checked with a
//! counting global allocator around 500 steps of a settled, tapped pile.

use polytap::num::Fx;
use polytap::scenes::{paper_column, settle};
use polytap::shape::ShapeKind;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

struct Counting;
static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn a_warm_step_allocates_nothing() {
    let mut w = paper_column::<Fx>(ShapeKind::Polygon(6), 300, 5, Fx::from_num(15));
    settle(&mut w, 20_000).unwrap().expect("settles");
    // Warm up through a whole tap so every buffer has reached its working size.
    w.tap(Fx::from_num(4));
    settle(&mut w, 20_000).unwrap().expect("settles");
    w.tap(Fx::from_num(4));
    COUNTING.store(true, Ordering::SeqCst);
    for _ in 0..500 {
        w.step().unwrap();
    }
    COUNTING.store(false, Ordering::SeqCst);
    assert_eq!(
        ALLOCS.load(Ordering::SeqCst),
        0,
        "allocations during 500 warm steps"
    );
}
