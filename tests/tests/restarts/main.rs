//! Runs that start their stages anew mid-run, through the real processes: a killed process
//! restarted, the pipelines of a scaled run, self-play's phase switches. Apart from `pipeline`,
//! whose tests call `orchestrator clean --min-age-s 0`: between two segments of a run none of its
//! iceoryx2 nodes is alive (the orchestrator's own node lives for a segment too), and such a clean
//! would take the run's shared memory from under it.

mod restart;
mod scale;
mod selfplay;
