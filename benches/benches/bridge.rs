//! The latency the Zenoh bridge of a run split across hosts adds (`orchestrator up --role`):
//! ping-pong between two iceoryx2 domains on this machine, as two hosts would have, each with its
//! own `link` process (services/link), the two linked over loopback TCP; against the same
//! ping-pong inside one domain.
//!
//! Payloads: one tick of one agent's transitions of a 1v1 (a row of 2·26 + 4 + 2 floats per
//! arena) for 1 and 16 arenas, 232 B and 3,712 B, and the paper's actor weights (26 → 256 → 256
//! → 4, 73,732 floats), 294,928 B. Method as in the hop benchmark ([`boidspe_benches::pingpong`]):
//! the round trip timed on the sender, one-way = RTT / 2, 200 warm-up rounds, then 1,000 timed
//! ones (100 with `--quick`; a tenth of that for the weights). The sender is this process, the
//! echo side a thread of it in the other domain; the links are the run's own binary with its
//! default timings. Nothing is pinned.
//!
//! `cargo bench -p boidspe-benches --bench bridge [-- --quick]` (after
//! `cargo build --release -p boidspe-link --features zenoh`) prints
//! `path,payload_bytes,p50_us,p99_us,p999_us,max_us` (one-way) per line.

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};

use boidspe_benches::pingpong::{self, summary};
use boidspe_orchestrator::cleanup::clean_run;
use boidspe_shared::bus::{Bus, TopicOwner};
use boidspe_shared::messages::{BENCH_PING, BENCH_PONG, CONTROL, Control, ControlCommand};
use boidspe_shared::stage::StageContext;
use iceoryx2::prelude::ipc;

/// Transitions of one agent for a tick at 1 and 16 arenas, and the actor's weights.
const SIZES: [usize; 3] = [58 * 4, 16 * 58 * 4, 73_732 * 4];

/// One domain of the benchmark: its context (the smoke scenario, for the link's ports and
/// attributes) and its bus, with the topics created as an orchestrator creates a run's.
struct Domain {
    ctx: StageContext,
    bus: Bus<ipc::Service>,
    _topics: (PingPongTopic, PingPongTopic, TopicOwner<ipc::Service, Control, ()>),
}

/// A direction of the ping-pong: a slice of bytes after a sequence number.
type PingPongTopic = TopicOwner<ipc::Service, [u8], u64>;

fn domain(run_id: &str, dir: &std::path::Path) -> Domain {
    let repo = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let file = repo.join("scenarios/smoke.toml");
    let text = std::fs::read_to_string(&file).expect("the smoke scenario");
    let scenario = dir.join(format!("{run_id}.toml"));
    std::fs::write(&scenario, &text).expect("scenario copy");
    let ctx = StageContext::from_text(run_id, &text, &scenario, dir).expect("a valid scenario");
    let bus = Bus::<ipc::Service>::join(run_id, "bench", ctx.topology(), ctx.scenario_hash).expect("join");
    let topics = (
        bus.create_slice_topic::<u64, u8>(&BENCH_PING).expect("create ping"),
        bus.create_slice_topic::<u64, u8>(&BENCH_PONG).expect("create pong"),
        bus.create_topic::<Control>(&CONTROL).expect("create control"),
    );
    Domain { ctx, bus, _topics: topics }
}

/// The link of `domain`, listening on or connecting to `endpoint`.
fn link(domain: &Domain, side: &str, endpoint: &str) -> Child {
    let exe = std::env::current_exe().expect("own path");
    let bin = exe.parent().and_then(|d| d.parent()).expect("target/<profile>/deps").join("link");
    assert!(bin.is_file(), "{} is missing: cargo build --release -p boidspe-link --features zenoh", bin.display());
    Command::new(bin)
        .args(["--run-id", &domain.ctx.run_id, "--run-dir"])
        .arg(&domain.ctx.run_dir)
        .arg("--scenario")
        .arg(domain.ctx.run_dir.join(format!("{}.toml", domain.ctx.run_id)))
        .args([side, endpoint])
        .stdin(Stdio::null())
        .spawn()
        .expect("link process")
}

/// Round trips from domain `from` to an echo thread in domain `to` (the same one: no bridge).
fn rounds(from: &Domain, to: &StageContext, size: usize, n: usize) -> Vec<u64> {
    let (run, topology, hash) = (to.run_id.clone(), to.topology(), to.scenario_hash);
    let echo = std::thread::spawn(move || {
        pingpong::echo(&Bus::<ipc::Service>::join(&run, "echo", topology, hash).expect("join"), size)
    });
    let ping = from.bus.slice_outlet::<u64, u8>(&BENCH_PING, size).expect("ping outlet");
    let pong = from.bus.slice_inlet::<u64, u8>(&BENCH_PONG).expect("pong inlet");
    let rtt = pingpong::rounds(&ping, &pong, size, n);
    echo.join().expect("echo thread");
    rtt
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let rounds_of = |size: usize| {
        let n = if quick { 100 } else { 1000 };
        if size > 64 * 1024 { (n / 10).max(20) } else { n }
    };
    let dir = std::env::temp_dir().join(format!("boidspe-bridge-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch dir");
    let ids = ["local", "a", "b"].map(|side| format!("bridge-{side}-{}", std::process::id()));
    println!("path,payload_bytes,p50_us,p99_us,p999_us,max_us");
    {
        let local = domain(&ids[0], &dir);
        for size in SIZES {
            println!("{}", summary("one-domain", size, rounds(&local, &local.ctx, size, rounds_of(size))));
        }
    }
    clean_run(&ids[0]);
    {
        let (a, b) = (domain(&ids[1], &dir), domain(&ids[2], &dir));
        let port =
            std::net::TcpListener::bind("127.0.0.1:0").expect("a free port").local_addr().expect("its address").port();
        let endpoint = format!("tcp/127.0.0.1:{port}");
        let mut links = [link(&a, "--listen", &endpoint), link(&b, "--connect", &endpoint)];
        for size in SIZES {
            println!("{}", summary("zenoh-bridge", size, rounds(&a, &b.ctx, size, rounds_of(size))));
        }
        // The stop, as a run's orchestrator sends it: each link lingers, then exits. The outlets
        // stay until then: a subscriber loses the samples of a publisher that is gone.
        let stops: Vec<_> = [&a, &b].iter().map(|d| d.bus.outlet::<Control>(&CONTROL).expect("control")).collect();
        for stop in &stops {
            stop.send(Control { command: ControlCommand::Stop as u32 }).expect("stop");
        }
        for link in &mut links {
            assert!(link.wait().expect("link exits").success(), "a link failed");
        }
    }
    for id in &ids[1..] {
        clean_run(id);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
