//! Hop latency: ping-pong between two processes over the project's bus (iceoryx2 publish-subscribe
//! plus an event, the receiver blocking on its listener with a stage's timeouts:
//! [`boidspe_benches::pingpong`]), against a Unix socket carrying serde/bincode messages, and
//! against crossbeam channels between two threads.
//!
//! Method: the sender writes the payload (every byte) into its buffer or loaned sample, sends it,
//! and the echo side answers with a payload of the same size written the same way; the round trip
//! is timed on the sender, one-way = RTT / 2. 200 warm-up rounds, then `rounds` timed ones (2,000,
//! 200 with `--quick`; a tenth of that at 1 MiB). Nothing is pinned.
//!
//! `cargo bench -p boidspe-benches --bench hop [-- --quick]` prints
//! `transport,payload_bytes,p50_us,p99_us,p999_us,max_us` (one-way) per line.

use std::io::{Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::process::{Command, Stdio};
use std::time::Instant;

use boidspe_benches::pingpong::{self, DONE, WARM_UP, fill, summary};
use boidspe_shared::bus::{Bus, Topology};
use boidspe_shared::messages::{BENCH_PING, BENCH_PONG};
use iceoryx2::prelude::ipc;

const SIZES: [usize; 5] = [64, 1024, 16 * 1024, 256 * 1024, 1024 * 1024];

fn rounds_for(size: usize, rounds: usize) -> usize {
    if size >= 1024 * 1024 { (rounds / 10).max(20) } else { rounds }
}

// ---- iceoryx2 -------------------------------------------------------------------------------

fn iceoryx2_echo(run_id: &str, size: usize) {
    pingpong::echo(
        &Bus::<ipc::Service>::join(run_id, "hop-echo", Topology { agents: 1, pipelines: 1 }, 0).expect("join"),
        size,
    );
}

fn iceoryx2_ping(size: usize, rounds: usize) -> Vec<u64> {
    let run_id = format!("hop-{}-{size}", std::process::id());
    let rtt = iceoryx2_rounds(&run_id, size, rounds);
    // Both sides are gone: nothing of the domain may stay in /dev/shm.
    boidspe_orchestrator::cleanup::clean_run(&run_id);
    rtt
}

fn iceoryx2_rounds(run_id: &str, size: usize, rounds: usize) -> Vec<u64> {
    let bus = Bus::<ipc::Service>::join(run_id, "hop-ping", Topology { agents: 1, pipelines: 1 }, 0).expect("join");
    let _ping_topic = bus.create_slice_topic::<u64, u8>(&BENCH_PING).expect("create ping");
    let _pong_topic = bus.create_slice_topic::<u64, u8>(&BENCH_PONG).expect("create pong");
    let ping = bus.slice_outlet::<u64, u8>(&BENCH_PING, size).expect("ping outlet");
    let pong = bus.slice_inlet::<u64, u8>(&BENCH_PONG).expect("pong inlet");
    let mut echo = Command::new(std::env::current_exe().expect("own path"))
        .args(["--echo", "iceoryx2", &size.to_string(), run_id])
        .stdin(Stdio::null())
        .spawn()
        .expect("echo process");
    let rtt = pingpong::rounds(&ping, &pong, size, rounds);
    echo.wait().expect("echo exits");
    rtt
}

// ---- Unix socket + serde/bincode --------------------------------------------------------------

#[derive(serde::Serialize, serde::Deserialize)]
struct Message {
    seq: u64,
    payload: Vec<u8>,
}

fn send(stream: &mut UnixStream, message: &Message) {
    let bytes = bincode::serialize(message).expect("serialize");
    stream.write_all(&(bytes.len() as u32).to_le_bytes()).expect("write");
    stream.write_all(&bytes).expect("write");
}

fn receive(stream: &mut UnixStream, buffer: &mut Vec<u8>) -> Message {
    let mut len = [0u8; 4];
    stream.read_exact(&mut len).expect("read");
    buffer.resize(u32::from_le_bytes(len) as usize, 0);
    stream.read_exact(buffer).expect("read");
    bincode::deserialize(buffer).expect("deserialize")
}

fn socket_echo(path: &str, size: usize) {
    let mut stream = UnixStream::connect(path).expect("connect");
    let mut buffer = Vec::new();
    loop {
        let message = receive(&mut stream, &mut buffer);
        if message.seq == DONE {
            return;
        }
        let payload = (0..size).map(|i| fill(message.seq, i)).collect();
        send(&mut stream, &Message { seq: message.seq, payload });
    }
}

fn socket_ping(size: usize, rounds: usize) -> Vec<u64> {
    let path = std::env::temp_dir().join(format!("boidspe-hop-{}.sock", std::process::id()));
    let _ = std::fs::remove_file(&path);
    let listener = UnixListener::bind(&path).expect("bind");
    let mut echo = Command::new(std::env::current_exe().expect("own path"))
        .args(["--echo", "socket", &size.to_string(), path.to_str().expect("utf-8 temp path")])
        .stdin(Stdio::null())
        .spawn()
        .expect("echo process");
    let (mut stream, _) = listener.accept().expect("accept");
    let mut buffer = Vec::new();
    let mut rtt = Vec::with_capacity(rounds);
    for round in 0..WARM_UP + rounds {
        let seq = round as u64;
        let start = Instant::now();
        let payload = (0..size).map(|i| fill(seq, i)).collect();
        send(&mut stream, &Message { seq, payload });
        let answer = receive(&mut stream, &mut buffer);
        assert_eq!(answer.seq, seq);
        if round >= WARM_UP {
            rtt.push(start.elapsed().as_nanos() as u64);
        }
    }
    send(&mut stream, &Message { seq: DONE, payload: Vec::new() });
    echo.wait().expect("echo exits");
    let _ = std::fs::remove_file(&path);
    rtt
}

// ---- crossbeam channels between threads ------------------------------------------------------

fn crossbeam_ping(size: usize, rounds: usize) -> Vec<u64> {
    let (to_echo, echo_in) = crossbeam_channel::bounded::<(u64, Vec<u8>)>(1);
    let (to_ping, ping_in) = crossbeam_channel::bounded::<(u64, Vec<u8>)>(1);
    let echo = std::thread::spawn(move || {
        while let Ok((seq, mut payload)) = echo_in.recv() {
            if seq == DONE {
                return;
            }
            payload.iter_mut().enumerate().for_each(|(i, b)| *b = fill(seq, i));
            to_ping.send((seq, payload)).expect("pong");
        }
    });
    let mut payload = vec![0u8; size];
    let mut rtt = Vec::with_capacity(rounds);
    for round in 0..WARM_UP + rounds {
        let seq = round as u64;
        let start = Instant::now();
        payload.iter_mut().enumerate().for_each(|(i, b)| *b = fill(seq, i));
        to_echo.send((seq, payload)).expect("ping");
        let (answer, back) = ping_in.recv().expect("pong");
        assert_eq!(answer, seq);
        payload = back;
        if round >= WARM_UP {
            rtt.push(start.elapsed().as_nanos() as u64);
        }
    }
    to_echo.send((DONE, Vec::new())).expect("done");
    echo.join().expect("echo thread");
    rtt
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).filter(|a| a != "--bench").collect();
    if args.first().map(String::as_str) == Some("--echo") {
        boidspe_shared::stage::orphan_guard();
        let size: usize = args[2].parse().expect("size");
        match args[1].as_str() {
            "iceoryx2" => iceoryx2_echo(&args[3], size),
            "socket" => socket_echo(&args[3], size),
            other => panic!("unknown transport {other}"),
        }
        return;
    }
    let rounds = if args.iter().any(|a| a == "--quick") { 200 } else { 2000 };
    println!("transport,payload_bytes,p50_us,p99_us,p999_us,max_us");
    for size in SIZES {
        let n = rounds_for(size, rounds);
        println!("{}", summary("iceoryx2", size, iceoryx2_ping(size, n)));
        println!("{}", summary("unix-socket+bincode", size, socket_ping(size, n)));
        println!("{}", summary("crossbeam-threads", size, crossbeam_ping(size, n)));
    }
}
