//! The `link` binary: bridges the services of a run that cross hosts
//! ([`CROSSES_HOSTS`](boidspe_shared::messages::CROSSES_HOSTS): transitions, episodes and health
//! up to the learner's host, weights and control down) between this host's iceoryx2 domain and
//! the other hosts' over Zenoh, with iceoryx2 0.10's link (core, tunnel, Zenoh carrier). The
//! orchestrator starts it when a run is split across hosts (`orchestrator up --role`).
//!
//! The link exports the local services its filter admits and mirrors the remote ones; both
//! hosts' orchestrators create the services first (with the run's attributes and room for the
//! link's ports), so the mirrors open them. It sleeps until a notification comes, from the other
//! side (the carrier's wake-up) or from this domain (listeners of its own on the crossing event
//! services), then moves what is pending on every bridge; discovery runs on a timer (on every
//! wake-up it cost a round trip several times longer). Waiting on iceoryx2's own primitives was
//! coarse: the wake-up listener's `timed_wait` overslept by milliseconds and a WaitSet's timeout
//! counts whole milliseconds, so the link `ppoll`s their descriptors (`benches/benches/bridge.rs`
//! compares the ways). After the run's stop message it goes on for `--linger-ms`, so that the
//! stop and the last samples cross, then exits.

use std::collections::BTreeMap;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::Context;
use boidspe_shared::bus::domain_config;
use boidspe_shared::messages::{CONTROL, Control, ControlCommand, ProcessSlot, crosses_hosts};
use boidspe_shared::stage::{Ended, StageArgs, StageContext, StageError, stage_main};
use clap::Parser;
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory;
use iceoryx2::service::static_config::messaging_pattern::MessagingPattern;
use iceoryx2_bb_posix::file_descriptor::FileDescriptorBased;
use iceoryx2_bb_posix::signal::SignalHandler;
use iceoryx2_integrations_zenoh_link_carrier::ZenohCarrier;
use iceoryx2_link::Link;
use iceoryx2_link_tunnel::Tunnel;

#[derive(Parser)]
#[command(name = "link", about = "Bridges a boids-pe run's host-crossing services to its other hosts over Zenoh")]
struct Cli {
    #[command(flatten)]
    stage: StageArgs,
    /// Zenoh endpoint to listen on (the learner's host), e.g. `tcp/0.0.0.0:7447`; repeatable.
    #[arg(long)]
    listen: Vec<String>,
    /// Zenoh endpoint to connect to (a rollout host), e.g. `tcp/learner-host:7447`; repeatable.
    #[arg(long)]
    connect: Vec<String>,
    /// Milliseconds between discovery cycles.
    #[arg(long, default_value_t = 100)]
    discovery_ms: u64,
    /// The longest the link waits for a notification, local or remote, before it looks at every
    /// bridge anyway (a lost notification costs at most this).
    #[arg(long, default_value_t = 10)]
    longest_wait_ms: u64,
    /// Milliseconds the link goes on bridging after the run's stop message.
    #[arg(long, default_value_t = 1000)]
    linger_ms: u64,
}

/// A Zenoh peer that listens on and connects to exactly the endpoints given: no multicast or
/// gossip scouting, so that runs on one network meet only whom they are told to.
fn zenoh_config(cli: &Cli) -> anyhow::Result<zenoh::Config> {
    let mut config = zenoh::Config::default();
    for (key, value) in [
        ("mode", "\"peer\"".to_string()),
        ("listen/endpoints", json_list(&cli.listen)),
        ("connect/endpoints", json_list(&cli.connect)),
        ("scouting/multicast/enabled", "false".to_string()),
        ("scouting/gossip/enabled", "false".to_string()),
    ] {
        config.insert_json5(key, &value).map_err(|e| anyhow::anyhow!("zenoh configuration `{key}` = {value}: {e}"))?;
    }
    Ok(config)
}

/// `["a","b"]`, each endpoint quoted (endpoints hold no quotes or backslashes: `endpoint::check`).
fn json_list(items: &[String]) -> String {
    let quoted: Vec<String> = items.iter().map(|i| format!("\"{i}\"")).collect();
    format!("[{}]", quoted.join(","))
}

/// Listeners of the link's own on this domain's host-crossing event services: a local
/// notification wakes the link at once (the listeners of the link's bridges are its own).
struct LocalWakes {
    node: Node<ipc::Service>,
    listeners: BTreeMap<String, (PortFactory<ipc::Service>, Listener<ipc::Service>)>,
}

impl LocalWakes {
    /// Listens on every host-crossing event service of the domain that it does not yet; true if
    /// it found a new one.
    fn refresh(&mut self, domain: &Config) -> anyhow::Result<bool> {
        let mut names = Vec::new();
        ipc::Service::list(domain, |details| {
            let name = details.static_details.name().as_str();
            if matches!(details.static_details.messaging_pattern(), MessagingPattern::Event(_))
                && crosses_hosts(name)
                && !self.listeners.contains_key(name)
            {
                names.push(name.to_string());
            }
            CallbackProgression::Continue
        })
        .map_err(|e| anyhow::anyhow!("listing the domain's services: {e:?}"))?;
        let found = !names.is_empty();
        for name in names {
            let service_name = ServiceName::new(&name).map_err(|e| anyhow::anyhow!("service `{name}`: {e:?}"))?;
            // A service gone since the listing is no matter: it has nothing to carry.
            let Ok(service) = self.node.service_builder(&service_name).event().open() else { continue };
            let listener =
                service.listener_builder().create().map_err(|e| anyhow::anyhow!("a listener on `{name}`: {e:?}"))?;
            self.listeners.insert(name, (service, listener));
        }
        Ok(found)
    }
}

/// Waits until one of `fds` is readable or `timeout` has passed (`ppoll`: the WaitSet's epoll
/// counts whole milliseconds, and the link's own wake-up listener is not of the domain's type).
fn wait_readable(fds: &mut [libc::pollfd], timeout: Duration) -> anyhow::Result<()> {
    let ts = libc::timespec {
        tv_sec: timeout.as_secs() as libc::time_t,
        tv_nsec: libc::c_long::from(timeout.subsec_nanos() as i32),
    };
    // SAFETY: `fds` is a valid, exclusively borrowed array of `fds.len()` pollfd; `ts` lives
    // through the call; a null signal mask leaves the process's as it is.
    #[allow(unsafe_code)]
    let rc = unsafe { libc::ppoll(fds.as_mut_ptr(), fds.len() as libc::nfds_t, &ts, std::ptr::null()) };
    if rc < 0 {
        let e = std::io::Error::last_os_error();
        if e.kind() != std::io::ErrorKind::Interrupted {
            anyhow::bail!("ppoll: {e}");
        }
    }
    Ok(())
}

/// The descriptor a listener waits on.
fn fd_of(listener: &impl FileDescriptorBased) -> libc::pollfd {
    // SAFETY: only read, to poll it; the listener keeps it open for as long as it lives, which is
    // longer than every wait on it.
    #[allow(unsafe_code)]
    let fd = unsafe { listener.file_descriptor().native_handle() };
    libc::pollfd { fd, events: libc::POLLIN, revents: 0 }
}

fn serve(ctx: &StageContext, cli: &Cli) -> anyhow::Result<Ended> {
    for endpoint in cli.listen.iter().chain(&cli.connect) {
        boidspe_shared::endpoint::check(endpoint)?;
    }
    if cli.listen.is_empty() && cli.connect.is_empty() {
        anyhow::bail!("a link needs --listen or --connect");
    }
    let bus = ctx.join::<ipc::Service>(ProcessSlot::Link)?;
    let control = bus.inlet::<Control>(&CONTROL)?;
    let domain = domain_config(&ctx.run_id);
    let node = || {
        NodeBuilder::new()
            .config(&domain)
            .create::<ipc::Service>()
            .map_err(|e| anyhow::anyhow!("the link's node: {e:?}"))
    };
    let mut local = LocalWakes { node: node()?, listeners: BTreeMap::new() };
    let carrier = ZenohCarrier::create(zenoh_config(cli)?)
        .map_err(|e| anyhow::anyhow!("zenoh session on {:?} / {:?}: {e}", cli.listen, cli.connect))?;
    let mut link = Link::new(node()?, Tunnel::new(carrier, &domain)).with_filter(|name| crosses_hosts(name.as_str()));
    let remote = link.listener().map_err(|e| anyhow::anyhow!("the link's wake-up listener: {e}"))?;
    tracing::info!(listen = ?cli.listen, connect = ?cli.connect, "link up");

    let (discovery, longest_wait, linger) = (
        Duration::from_millis(cli.discovery_ms),
        Duration::from_millis(cli.longest_wait_ms),
        Duration::from_millis(cli.linger_ms),
    );
    let mut next_discovery = Instant::now();
    let mut stop_at = None;
    let mut fds = Vec::new();
    let (mut failed_cycles, mut bridged) = (0u64, false);
    loop {
        if SignalHandler::termination_requested() {
            return Ok(Ended::Terminated);
        }
        let now = Instant::now();
        if now >= next_discovery {
            // A failed cycle leaves the link usable: say so, and go on.
            if let Err(e) = link.discover() {
                failed_cycles += 1;
                if failed_cycles.is_power_of_two() {
                    tracing::warn!(failed_cycles, "discovery: {e}");
                }
            }
            let bridging = !link.bridges().empty();
            if bridging != bridged {
                tracing::info!(bridging, "bridges to the other side");
                bridged = bridging;
            }
            if local.refresh(&domain)? || fds.is_empty() {
                fds = std::iter::once(fd_of(&remote)).chain(local.listeners.values().map(|(_, l)| fd_of(l))).collect();
            }
            next_discovery = now + discovery;
        }
        if let Err(e) = link.propagate() {
            failed_cycles += 1;
            if failed_cycles.is_power_of_two() {
                tracing::warn!(failed_cycles, "propagation: {e}");
            }
        }
        while stop_at.is_none()
            && let Some(c) = control.receive()?
        {
            if c.command == ControlCommand::Stop as u32 {
                stop_at = Some(now + linger);
            }
        }
        if stop_at.is_some_and(|at| now >= at) {
            return Ok(Ended::Stopped);
        }
        let until = next_discovery.min(stop_at.unwrap_or(next_discovery));
        wait_readable(&mut fds, until.saturating_duration_since(Instant::now()).min(longest_wait))?;
        let drain = |e: &dyn std::fmt::Debug| anyhow::anyhow!("draining a wake-up: {e:?}");
        remote.try_wait(|_| {}).map_err(|e| drain(&e))?;
        for (_, listener) in local.listeners.values() {
            listener.try_wait(|_| {}).map_err(|e| drain(&e))?;
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    stage_main(ProcessSlot::Link, &cli.stage, |ctx| {
        serve(ctx, &cli).context("link").map_err(|e| StageError::Failure(format!("{e:#}")))
    })
}
