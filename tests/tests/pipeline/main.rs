//! The pipeline through its real processes (`orchestrator up` and its stages), in one test binary:
//! each test binary links every service's dependencies, and one link instead of four is minutes
//! of a fresh build on two cores. The runs that start their stages anew mid-run are in
//! `restarts`, run after this binary (see there). The tests that run whole pipelines inside the
//! test process (`in_process`, `stall`) keep binaries of their own: two such pipelines in one
//! process interfered with each other.

mod cross_host;
mod e2e;
mod faults;
mod learning;

/// Held by every test that runs `orchestrator clean`, which removes the memory of every dead run on
/// the machine: a test that kills a run and checks what its own `clean` reports needs no other
/// test's `clean` to get there first.
static CLEANING: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// [`CLEANING`], held also after a test that held it failed.
pub fn cleaning() -> std::sync::MutexGuard<'static, ()> {
    CLEANING.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// `orchestrator clean --min-age-s 0` under [`CLEANING`]: removes every dead run's memory.
pub fn clean_dead_runs() {
    let _cleaning = cleaning();
    let _ = boidspe_tests::orchestrator(&["clean", "--min-age-s", "0"]);
}
