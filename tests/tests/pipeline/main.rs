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
