//! The orchestrator: validates a scenario, creates the run's services, spawns and supervises the
//! stage processes, collects episodes, evaluates, reports what a learning run learned, and writes
//! the run directory.

/// `println!` that does not panic when stdout's reader has gone (`orchestrator up … | head`):
/// the write's SIGPIPE stops the run as a hangup does ([`supervisor::stop_on_hangup`]), and what
/// is left to say is dropped.
#[macro_export]
macro_rules! say {
    // Text as it is, no newline added (a table read back from a file).
    (text: $text:expr) => {{
        use std::io::Write as _;
        let _ = std::io::stdout().write_all(AsRef::<[u8]>::as_ref(&$text));
    }};
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

pub mod approach;
pub mod cleanup;
pub mod conductor;
pub mod crossplay;
pub mod eval;
pub mod learning;
pub mod opponents;
pub mod plot;
pub mod recording;
pub mod run;
pub mod selfplay;
pub mod supervisor;
