//! Benchmarks live in `benches/`; run them with `cargo bench -p boidspe-benches`. What two of
//! them share lives here.

/// The iceoryx2 ping-pong of the hop benchmark (`benches/hop.rs`, two processes of one domain)
/// and the bridge benchmark (`benches/bridge.rs`, two domains joined by the Zenoh link), over
/// [`BENCH_PING`](boidspe_shared::messages::BENCH_PING) and
/// [`BENCH_PONG`](boidspe_shared::messages::BENCH_PONG). The sender writes every byte of the
/// payload into its loaned sample, the echo side answers with a payload of the same size written
/// the same way; the round trip is timed on the sender, one-way = RTT / 2. Each side waits as a
/// stage does: a notification that brought nothing is looked after again within
/// [`RECHECK`](boidspe_shared::bus::RECHECK).
pub mod pingpong {
    use std::time::{Duration, Instant};

    use boidspe_shared::bus::{Bus, IDLE_REPORT, RECHECK, SliceInlet, SliceOutlet};
    use boidspe_shared::messages::{BENCH_PING, BENCH_PONG};
    use iceoryx2::prelude::ipc;

    /// Rounds before the timed ones.
    pub const WARM_UP: usize = 200;
    /// Header value that tells the echo side to finish (it answers with the same header).
    pub const DONE: u64 = u64::MAX;
    /// How long the sender waits for an answer before it sends the ping again: across the
    /// Zenoh bridge a sample is now and then lost (seen once in CI: both sides then waited for
    /// good), and a lost round shows as a round trip this long.
    pub const RESEND: Duration = Duration::from_secs(1);
    /// How many times the sender sends [`DONE`] before it gives up on the echo's answer.
    const DONE_TRIES: u32 = 5;

    /// Byte `i` of the payload of round `seq`.
    pub fn fill(seq: u64, i: usize) -> u8 {
        (seq as usize).wrapping_add(i) as u8
    }

    /// `transport,payload_bytes,p50_us,p99_us,p999_us,max_us`, one-way, from round trips in ns.
    pub fn summary(transport: &str, size: usize, mut rtt_ns: Vec<u64>) -> String {
        rtt_ns.sort_unstable();
        let oneway = |p: f64| rtt_ns[((rtt_ns.len() - 1) as f64 * p).round() as usize] as f64 / 2e3;
        format!("{transport},{size},{:.2},{:.2},{:.2},{:.2}", oneway(0.5), oneway(0.99), oneway(0.999), oneway(1.0))
    }

    /// The echo side: answers every ping of `bus`'s domain with a pong of `size` bytes until
    /// [`DONE`].
    pub fn echo(bus: &Bus<ipc::Service>, size: usize) {
        let ping = bus.slice_inlet::<u64, u8>(&BENCH_PING).expect("ping inlet");
        let pong = bus.slice_outlet::<u64, u8>(&BENCH_PONG, size).expect("pong outlet");
        let mut timeout = IDLE_REPORT;
        loop {
            let woken = ping.listener().timed_wait(|_| {}, timeout).expect("wait") > 0;
            timeout = if woken { RECHECK } else { IDLE_REPORT };
            while let Some(sample) = ping.receive().expect("receive") {
                timeout = IDLE_REPORT;
                let seq = *sample.user_header();
                drop(sample);
                pong.publish(seq, size, |i| fill(seq, i)).expect("pong");
                if seq == DONE {
                    return;
                }
            }
        }
    }

    /// The sender: pings until the echo side first answers (until then pings are lost), then
    /// [`WARM_UP`] + `rounds` rounds, the last `rounds` timed (a late answer to a connecting ping
    /// is passed over; a ping unanswered for [`RESEND`] is sent again); then tells the echo side
    /// to finish. The round trips in ns.
    pub fn rounds(
        ping: &SliceOutlet<ipc::Service, u64, u8>,
        pong: &SliceInlet<ipc::Service, u64, u8>,
        size: usize,
        rounds: usize,
    ) -> Vec<u64> {
        let mut seq = 0u64;
        'connect: loop {
            // Fails with "no subscriber" until the echo side has its port.
            let _ = ping.publish(seq, size, |i| fill(seq, i));
            let deadline = Instant::now() + Duration::from_millis(20);
            while Instant::now() < deadline {
                if pong.receive().expect("receive").is_some() {
                    break 'connect;
                }
                std::thread::sleep(Duration::from_micros(200));
            }
        }
        let mut rtt = Vec::with_capacity(rounds);
        for round in 0..WARM_UP + rounds {
            seq += 1;
            let start = Instant::now();
            ping.publish(seq, size, |i| fill(seq, i)).expect("ping");
            let mut sent = start;
            let mut timeout = IDLE_REPORT;
            'answered: loop {
                if sent.elapsed() >= RESEND {
                    eprintln!("round {seq}: no answer in {RESEND:?}, the ping sent again");
                    ping.publish(seq, size, |i| fill(seq, i)).expect("ping");
                    sent = Instant::now();
                }
                let woken = pong.listener().timed_wait(|_| {}, timeout).expect("wait") > 0;
                timeout = if woken { RECHECK } else { IDLE_REPORT };
                while let Some(sample) = pong.receive().expect("receive") {
                    let answer = *sample.user_header();
                    assert!(answer <= seq, "an answer to a ping not sent yet");
                    if answer == seq {
                        break 'answered;
                    }
                }
            }
            if round >= WARM_UP {
                rtt.push(start.elapsed().as_nanos() as u64);
            }
        }
        for _ in 0..DONE_TRIES {
            ping.publish(DONE, 1, |_| 0).expect("done");
            let deadline = Instant::now() + RESEND;
            while Instant::now() < deadline {
                let _ = pong.listener().timed_wait(|_| {}, RECHECK).expect("wait");
                while let Some(sample) = pong.receive().expect("receive") {
                    if *sample.user_header() == DONE {
                        return rtt;
                    }
                }
            }
        }
        eprintln!("the echo side did not answer {DONE_TRIES} DONEs");
        rtt
    }
}
