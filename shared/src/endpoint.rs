//! Zenoh endpoints of a run split across hosts (`orchestrator up --listen/--connect`, the link's
//! own flags), checked before anything starts. Zenoh writes an endpoint
//! `<proto>/<address>[?<metadata>][#<config>]` (zenoh-protocol 1.9, `core/endpoint.rs`); the
//! transports are the ones iceoryx2 0.10's Zenoh carrier builds Zenoh with.

/// The transports the link's Zenoh has (`iceoryx2-integrations-zenoh-link-carrier` 0.10's features).
pub const LINK_TRANSPORTS: [&str; 5] = ["tcp", "udp", "tls", "quic", "unixsock-stream"];

/// What is wrong with an endpoint, in words that name it.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum EndpointError {
    #[error("`{0}` is not a Zenoh endpoint: no `<transport>/` ({EXAMPLE})")]
    NoTransport(String),
    #[error("`{endpoint}`: transport `{transport}` is not one of the link's ({})", LINK_TRANSPORTS.join(", "))]
    UnknownTransport { endpoint: String, transport: String },
    #[error("`{0}`: an endpoint holds no quotes or backslashes")]
    Quoted(String),
    #[error("`{endpoint}` has no address after `{transport}/` ({EXAMPLE})")]
    NoAddress { endpoint: String, transport: String },
    #[error("`{endpoint}`: the address `{address}` is not `host:port` with a port 1 to 65535 ({EXAMPLE})")]
    NotHostPort { endpoint: String, address: String },
}

const EXAMPLE: &str = "e.g. tcp/10.0.0.1:7447";

/// Refuses an endpoint the link could not use, saying what is wrong with it: no transport, one
/// the link lacks, no address, a network address without `host:port`, or a quote or backslash
/// (the link hands endpoints to Zenoh's JSON5 configuration).
pub fn check(endpoint: &str) -> Result<(), EndpointError> {
    let Some((transport, rest)) = endpoint.split_once('/') else {
        return Err(EndpointError::NoTransport(endpoint.into()));
    };
    if !LINK_TRANSPORTS.contains(&transport) {
        return Err(EndpointError::UnknownTransport { endpoint: endpoint.into(), transport: transport.into() });
    }
    if endpoint.contains(['"', '\\']) {
        return Err(EndpointError::Quoted(endpoint.into()));
    }
    let address = &rest[..rest.find(['?', '#']).unwrap_or(rest.len())];
    if address.is_empty() {
        return Err(EndpointError::NoAddress { endpoint: endpoint.into(), transport: transport.into() });
    }
    if transport != "unixsock-stream" {
        let port = address.rsplit_once(':').filter(|(host, _)| !host.is_empty()).map(|(_, port)| port.parse::<u16>());
        if !matches!(port, Some(Ok(p)) if p > 0) {
            return Err(EndpointError::NotHostPort { endpoint: endpoint.into(), address: address.into() });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_endpoints_of_the_readme_and_the_tests_pass() {
        for e in [
            "tcp/0.0.0.0:7447",
            "tcp/10.0.0.1:7447",
            "tcp/learner-host:7447",
            "tcp/[::1]:7447",
            "udp/127.0.0.1:7447?rel=1",
            "unixsock-stream//tmp/link.sock",
            "tls/host:7447#iface=eth0",
        ] {
            assert_eq!(check(e), Ok(()), "{e}");
        }
    }

    #[test]
    fn a_malformed_endpoint_is_refused_with_what_is_wrong() {
        for (e, says) in [
            ("foo", "no `<transport>/`"),
            ("ws/host:7447", "transport `ws` is not one of the link's"),
            ("tcp/", "has no address"),
            ("tcp/?x=1", "has no address"),
            ("tcp/host", "is not `host:port`"),
            ("tcp/:7447", "is not `host:port`"),
            ("tcp/host:0", "is not `host:port`"),
            ("tcp/host:70000", "is not `host:port`"),
            ("tcp/\"host\":1", "no quotes or backslashes"),
        ] {
            let err = check(e).expect_err(e).to_string();
            assert!(err.contains(says), "{e}: {err}");
        }
    }
}
