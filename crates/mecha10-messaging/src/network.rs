//! How a process joins the network of other processes and machines.

use serde::{Deserialize, Serialize};

/// The `network` section of `mecha10.json`, and what the supervisor hands each node process.
///
/// On one machine nothing needs configuring: `mecha10 dev` runs a zenoh router on a loopback
/// port and tells every node process to connect to it; peers then find each other through the
/// router and talk directly. To join a robot and a laptop, list the other side in `connect`
/// (e.g. `"tcp/192.168.1.20:7447"`) or open a port with `listen`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NetworkConfig {
    /// zenoh mode of this process: `peer` (default), `client` or `router`.
    pub mode: NetworkMode,
    /// Endpoints to connect to, e.g. `tcp/127.0.0.1:7447`.
    pub connect: Vec<String>,
    /// Endpoints to listen on, e.g. `tcp/0.0.0.0:7447`.
    pub listen: Vec<String>,
    /// Whether to find peers by UDP multicast on the local network. Off by default: it is
    /// often blocked, and it makes robots on one LAN join each other's networks unasked.
    pub multicast_scouting: bool,
    /// Whether large messages between processes of one machine go through shared memory.
    pub shared_memory: bool,
    /// Size in bytes of the shared-memory pool used for large messages.
    pub shared_memory_pool_bytes: usize,
}

impl Default for NetworkConfig {
    fn default() -> Self {
        Self {
            mode: NetworkMode::Peer,
            connect: Vec::new(),
            listen: Vec::new(),
            multicast_scouting: false,
            shared_memory: true,
            shared_memory_pool_bytes: 64 * 1024 * 1024,
        }
    }
}

/// Checks one endpoint of `connect` or `listen`: `tcp/<host>:<port>`, the only transport this
/// build carries, with zenoh's optional `?metadata` or `#config` after it. Says what is wrong.
///
/// ```
/// use mecha10_messaging::check_endpoint;
///
/// assert!(check_endpoint("tcp/192.168.1.20:7447").is_ok());
/// assert!(check_endpoint("tcp/[::1]:7447").is_ok());
/// assert!(check_endpoint("192.168.1.20:7447").unwrap_err().contains("tcp/"));
/// assert!(check_endpoint("tcp/robot.local").unwrap_err().contains("port"));
/// ```
pub fn check_endpoint(endpoint: &str) -> Result<(), String> {
    let Some((protocol, rest)) = endpoint.split_once('/') else {
        return Err(format!(
            "`{endpoint}` names no transport: endpoints look like `tcp/<host>:<port>`"
        ));
    };
    if protocol != "tcp" {
        return Err(format!(
            "transport `{protocol}` is not built in; this build speaks `tcp` only"
        ));
    }
    let address = rest.split(['?', '#']).next().unwrap_or_default();
    let Some((host, port)) = address.rsplit_once(':') else {
        return Err(format!(
            "`{endpoint}` has no port: write `tcp/{address}:7447`"
        ));
    };
    let host_ok = match host.strip_prefix('[') {
        Some(v6) => v6.strip_suffix(']').is_some_and(|h| !h.is_empty()),
        None => !host.is_empty() && !host.contains(['[', ']', '/', ' ']),
    };
    if !host_ok {
        return Err(format!("`{endpoint}` has no valid host before `:{port}`"));
    }
    if port.parse::<u16>().is_err() {
        return Err(format!(
            "`{port}` is not a port (0 to 65535) in `{endpoint}`"
        ));
    }
    Ok(())
}

/// Checks an endpoint to `listen` on: [`check_endpoint`], then [`check_listen_host`].
/// (An endpoint to `connect` to is not resolved: the robot may be off the network now.)
///
/// ```
/// use mecha10_messaging::check_listen_endpoint;
///
/// assert!(check_listen_endpoint("tcp/0.0.0.0:7447").is_ok());
/// assert!(check_listen_endpoint("tcp/127.0.0.1:7447").is_ok());
/// // 192.0.2.0/24 is TEST-NET-1: documentation only, never an address of this machine.
/// let why = check_listen_endpoint("tcp/192.0.2.55:7447").unwrap_err();
/// assert!(why.contains("not an address of this machine"), "{why}");
/// ```
pub fn check_listen_endpoint(endpoint: &str) -> Result<(), String> {
    check_endpoint(endpoint)?;
    check_listen_host(endpoint)
}

/// Checks that the host of a well-formed `listen` endpoint ([`check_endpoint`]) resolves to
/// an address of this machine, since a process can only open a port on one of its own.
///
/// It binds a TCP socket to each address the host resolves to, on port 0 (a free port, so a
/// session already listening on the endpoint's port does not fail the check), and closes it
/// at once: nothing is sent, nothing is connected to. An address that is not this machine's
/// fails to bind locally (`EADDRNOTAVAIL`), which is what the bus would meet when it starts.
pub fn check_listen_host(endpoint: &str) -> Result<(), String> {
    use std::net::ToSocketAddrs as _;
    let address = endpoint
        .split_once('/')
        .map(|(_, rest)| rest.split(['?', '#']).next().unwrap_or_default())
        .unwrap_or_default();
    let resolved: Vec<std::net::SocketAddr> = match address.to_socket_addrs() {
        Ok(addresses) => addresses.collect(),
        Err(e) => {
            return Err(format!(
                "cannot listen on `{endpoint}`: its host does not resolve ({e})"
            ))
        }
    };
    let mut refused = None;
    for mut candidate in resolved.iter().copied() {
        candidate.set_port(0);
        match std::net::TcpListener::bind(candidate) {
            Ok(_) => return Ok(()),
            Err(e) => refused = Some((candidate.ip(), e)),
        }
    }
    match refused {
        None => Err(format!("the host of `{endpoint}` resolves to no address")),
        Some((ip, e)) => Err(format!(
            "cannot listen on `{endpoint}`: {ip} is not an address of this machine \
             (binding it: {e})"
        )),
    }
}

/// The smallest and largest `shared_memory_pool_bytes`: 1 MiB to 4 GiB.
pub const SHARED_MEMORY_POOL_BYTES: std::ops::RangeInclusive<usize> = (1 << 20)..=(1 << 32);

/// The role of a process in the zenoh network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum NetworkMode {
    /// Talks to other peers directly; the default.
    #[default]
    Peer,
    /// Talks only through the router it connects to.
    Client,
    /// Routes for others.
    Router,
}

impl NetworkMode {
    /// The name zenoh's configuration uses.
    pub fn as_str(self) -> &'static str {
        match self {
            NetworkMode::Peer => "peer",
            NetworkMode::Client => "client",
            NetworkMode::Router => "router",
        }
    }
}

/// Environment variables through which a supervisor tells a node process how to join.
pub mod env {
    /// Comma-separated endpoints to connect to.
    pub const CONNECT: &str = "MECHA10_ZENOH_CONNECT";
    /// Comma-separated topics that have subscribers in the session, from its static
    /// topology: a first publication on one waits (bounded) until a subscriber is matched.
    pub const AWAIT_SUBSCRIBERS: &str = "MECHA10_AWAIT_SUBSCRIBERS";
    /// Comma-separated endpoints to listen on.
    pub const LISTEN: &str = "MECHA10_ZENOH_LISTEN";
    /// `peer`, `client` or `router`.
    pub const MODE: &str = "MECHA10_ZENOH_MODE";
}

impl NetworkConfig {
    /// Checks every endpoint of `connect` ([`check_endpoint`]) and `listen`
    /// ([`check_listen_endpoint`]) and the pool size ([`SHARED_MEMORY_POOL_BYTES`]); the
    /// error names the field and the value.
    pub fn check(&self) -> Result<(), String> {
        for endpoint in &self.connect {
            check_endpoint(endpoint).map_err(|why| format!("network connect: {why}"))?;
        }
        for endpoint in &self.listen {
            check_listen_endpoint(endpoint).map_err(|why| format!("network listen: {why}"))?;
        }
        self.check_pool()
            .map_err(|why| format!("network shared_memory_pool_bytes: {why}"))
    }

    /// Checks `shared_memory_pool_bytes` against [`SHARED_MEMORY_POOL_BYTES`].
    pub fn check_pool(&self) -> Result<(), String> {
        if SHARED_MEMORY_POOL_BYTES.contains(&self.shared_memory_pool_bytes) {
            return Ok(());
        }
        Err(format!(
            "expected a number of bytes from {} (1 MiB) to {} (4 GiB), found {}",
            SHARED_MEMORY_POOL_BYTES.start(),
            SHARED_MEMORY_POOL_BYTES.end(),
            self.shared_memory_pool_bytes
        ))
    }

    /// A node process's configuration: defaults, with what a supervisor set in the
    /// environment on top.
    pub fn from_env() -> Self {
        Self::default().with_env_overrides()
    }

    /// `self` with the endpoints and mode a supervisor set in the environment in place of
    /// its own; everything else (shared memory, scouting) stays as configured.
    pub fn with_env_overrides(mut self) -> Self {
        let list = |v: String| -> Vec<String> {
            v.split(',')
                .map(str::trim)
                .filter(|s| !s.is_empty())
                .map(String::from)
                .collect()
        };
        if let Ok(v) = std::env::var(env::CONNECT) {
            self.connect = list(v);
        }
        if let Ok(v) = std::env::var(env::LISTEN) {
            self.listen = list(v);
        }
        if let Ok(v) = std::env::var(env::MODE) {
            match v.as_str() {
                "peer" => self.mode = NetworkMode::Peer,
                "client" => self.mode = NetworkMode::Client,
                "router" => self.mode = NetworkMode::Router,
                other => tracing::warn!(
                    "{}=`{other}` is not a zenoh mode (peer, client, router); keeping {}",
                    env::MODE,
                    self.mode.as_str()
                ),
            }
        }
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_are_checked_with_the_list_they_are_in() {
        let mut network = NetworkConfig {
            connect: vec![
                "tcp/127.0.0.1:7447".into(),
                "tcp/[::1]:7447?iface=lo".into(),
            ],
            listen: vec!["tcp/0.0.0.0:0".into()],
            ..Default::default()
        };
        assert_eq!(network.check(), Ok(()));
        network.listen.push("udp/0.0.0.0:7447".into());
        let why = network.check().unwrap_err();
        assert!(why.starts_with("network listen: transport `udp`"), "{why}");
        network.listen.clear();
        network.connect.push("tcp/host:port".into());
        assert!(network
            .check()
            .unwrap_err()
            .contains("`port` is not a port"));
        network.connect = vec!["tcp/:7447".into()];
        assert!(network.check().unwrap_err().contains("no valid host"));
    }

    #[test]
    fn a_listen_address_of_another_machine_is_refused_before_the_bus_starts() {
        // Only binds (port 0, closed at once); nothing is sent. 192.0.2.0/24 is TEST-NET-1.
        let why = check_listen_endpoint("tcp/192.0.2.55:7447").unwrap_err();
        assert!(
            why.starts_with("cannot listen on `tcp/192.0.2.55:7447`: 192.0.2.55 is not an address of this machine (binding it: "),
            "{why}"
        );
        assert_eq!(check_listen_endpoint("tcp/localhost:7447"), Ok(()));
        // The port is not taken by the check, so one in use here still passes.
        let taken = std::net::TcpListener::bind("127.0.0.1:0").expect("a loopback port");
        let port = taken.local_addr().expect("its address").port();
        assert_eq!(
            check_listen_endpoint(&format!("tcp/127.0.0.1:{port}")),
            Ok(())
        );
    }
}
