//! The `link` binary: bridges the services of a run that cross hosts
//! ([`CROSSES_HOSTS`](boidspe_shared::messages::CROSSES_HOSTS): transitions, episodes and health
//! up to the learner's host, weights and control down) between this host's iceoryx2 domain and
//! the other hosts' over Zenoh, with iceoryx2 0.10's link (core, tunnel, Zenoh carrier). The
//! orchestrator starts it when a run is split across hosts (`orchestrator up --role`).
//!
//! The link exports the local services its filter admits and mirrors the remote ones; both
//! hosts' orchestrators create the services first (with the run's attributes and room for the
//! link's ports), so the mirrors open them. It polls: local samples cross within `--poll-us`, a
//! remote arrival wakes it at once, and discovery runs on a timer (on every wake-up it cost
//! ~6 ms a round trip against 0.3–0.6 ms, measured with a prototype on this machine's loopback).
//! After the run's stop message it goes on for `--linger-ms`, so that the stop and the last
//! samples cross, then exits.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::Context;
use boidspe_shared::bus::domain_config;
use boidspe_shared::messages::{CONTROL, Control, ControlCommand, ProcessSlot, crosses_hosts};
use boidspe_shared::stage::{Ended, StageArgs, StageContext, StageError, stage_main};
use clap::Parser;
use iceoryx2::prelude::*;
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
    /// Microseconds between looks at the local services when nothing arrives from afar.
    #[arg(long, default_value_t = 500)]
    poll_us: u64,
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

/// `["a","b"]`, each endpoint quoted (endpoints hold no quotes or backslashes: checked).
fn json_list(items: &[String]) -> String {
    let quoted: Vec<String> = items.iter().map(|i| format!("\"{i}\"")).collect();
    format!("[{}]", quoted.join(","))
}

fn serve(ctx: &StageContext, cli: &Cli) -> anyhow::Result<Ended> {
    if let Some(bad) = cli.listen.iter().chain(&cli.connect).find(|e| e.contains(['"', '\\']) || !e.contains('/')) {
        anyhow::bail!("`{bad}` is not a Zenoh endpoint (e.g. tcp/10.0.0.1:7447)");
    }
    if cli.listen.is_empty() && cli.connect.is_empty() {
        anyhow::bail!("a link needs --listen or --connect");
    }
    let bus = ctx.join::<ipc::Service>(ProcessSlot::Link)?;
    let control = bus.inlet::<Control>(&CONTROL)?;
    let domain = domain_config(&ctx.run_id);
    let node = NodeBuilder::new().config(&domain).create::<ipc::Service>().map_err(|e| anyhow::anyhow!("the link's node: {e:?}"))?;
    let carrier = ZenohCarrier::create(zenoh_config(cli)?).map_err(|e| anyhow::anyhow!("zenoh session on {:?} / {:?}: {e}", cli.listen, cli.connect))?;
    let mut link = Link::new(node, Tunnel::new(carrier, &domain)).with_filter(|name| crosses_hosts(name.as_str()));
    let wake = link.listener().map_err(|e| anyhow::anyhow!("the link's wake-up listener: {e}"))?;
    tracing::info!(listen = ?cli.listen, connect = ?cli.connect, "link up");

    let (discovery, poll, linger) =
        (Duration::from_millis(cli.discovery_ms), Duration::from_micros(cli.poll_us), Duration::from_millis(cli.linger_ms));
    let mut next_discovery = Instant::now();
    let mut stop_at = None;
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
        wake.timed_wait(|_| {}, poll).map_err(|e| anyhow::anyhow!("the link's wake-up listener: {e:?}"))?;
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    stage_main(ProcessSlot::Link, &cli.stage, |ctx| serve(ctx, &cli).context("link").map_err(|e| StageError::Failure(format!("{e:#}"))))
}
