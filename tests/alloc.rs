//! The evaluation path allocates nothing: a counting global allocator watches it. It counts
//! the allocations of the test's own thread only, so the test harness's other threads (which
//! allocate now and then, more often on a loaded machine) cannot make it fail.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use trainsweep::sim::study::box_designs;
use trainsweep::{evaluate, evaluate_many, CoastMethod, Evaluation, Params, SimOptions};

struct Counting;

thread_local! {
    /// Allocations made by this thread (a const initialiser: reading it allocates nothing).
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    // `try_with`: a thread being torn down has no slot any more, and is not the one watched.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn evaluating_designs_allocates_nothing() {
    let p = Params::default();
    let designs = box_designs(&p, 200);
    let mut out = vec![evaluate(&p, &designs[0], &SimOptions::default()); designs.len()];
    let rk4 = SimOptions {
        coast: CoastMethod::Rk4,
        ..SimOptions::default()
    };
    let before = allocations();
    let mut feasible = 0usize;
    for d in &designs {
        feasible += evaluate(&p, d, &SimOptions::default()).feasible() as usize;
        feasible += evaluate(&p, d, &rk4).feasible() as usize;
    }
    evaluate_many(&p, &designs, &SimOptions::default(), &mut out);
    let after = allocations();
    assert_eq!(after - before, 0, "allocations in the evaluation path");
    // Keep the work observable.
    assert!(feasible <= 2 * designs.len());
    assert!(out.iter().all(|e: &Evaluation| e.outcome.x_stop_m >= 0.0));
}
