//! Replicas of pmtg-server behind `--target`: literal addresses and DNS
//! names (`dns:///pmtg.NAMESPACE.svc.cluster.local:50051`, every address the
//! name resolves to, re-resolved before every batch), and a batch runner
//! that spreads calls over the replicas that answer and runs a call again
//! elsewhere when its replica dies, hangs past the call timeout or drains.
//!
//! A rollout is a pure function of its policy and seed, so running one again
//! on another replica gives the same result: a disturbed run's curve is an
//! undisturbed one's.

use std::collections::VecDeque;
use std::future::Future;
use std::net::SocketAddr;
use std::time::{Duration, Instant};

use pmtg_proto::client::{Client, ClientOptions};
use tonic::{Code, Status};

use crate::commands::say;

/// One `--target` value.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TargetSpec {
    /// `host:port`, `http(s)://host:port` or `unix:/path`: one replica.
    Literal(String),
    /// `dns:///host:port` (gRPC's name syntax): every address `host` resolves to.
    Dns {
        /// The name to resolve.
        host: String,
        /// The port of every replica.
        port: u16,
    },
}

impl TargetSpec {
    /// Parses a `--target`. `dns:///host:port` and `dns:host:port` resolve
    /// through the system resolver; `dns://SERVER/host:port` (a chosen DNS
    /// server) is refused, as is a name without a port.
    pub fn parse(s: &str) -> Result<Self, String> {
        let Some(rest) = s.strip_prefix("dns:") else {
            if s.is_empty() {
                return Err("--target: an empty address".into());
            }
            return Ok(Self::Literal(s.to_owned()));
        };
        let name = match rest.strip_prefix("//") {
            Some(with_authority) => match with_authority.split_once('/') {
                Some(("", name)) => name,
                Some((authority, _)) => {
                    return Err(format!(
                        "--target {s}: a DNS server in the name ({authority:?}) is not supported; \
                         use dns:///HOST:PORT and the system resolver"
                    ));
                }
                None => return Err(format!("--target {s}: expected dns:///HOST:PORT")),
            },
            None => rest,
        };
        let (host, port) = name
            .rsplit_once(':')
            .ok_or_else(|| format!("--target {s}: a DNS target needs a port (dns:///HOST:PORT)"))?;
        let port: u16 = port.parse().map_err(|_| format!("--target {s}: port {port:?} is not a number in 1..65535"))?;
        if host.is_empty() || port == 0 {
            return Err(format!("--target {s}: expected dns:///HOST:PORT with a host and a port in 1..65535"));
        }
        Ok(Self::Dns { host: host.trim_start_matches('[').trim_end_matches(']').to_owned(), port })
    }

    /// The addresses behind this target now (sorted; a literal is itself).
    pub async fn resolve(&self) -> Result<Vec<String>, String> {
        match self {
            Self::Literal(a) => Ok(vec![a.clone()]),
            Self::Dns { host, port } => {
                let mut addrs: Vec<SocketAddr> = tokio::net::lookup_host((host.as_str(), *port))
                    .await
                    .map_err(|e| format!("--target dns:///{host}:{port}: cannot resolve: {e}"))?
                    .collect();
                addrs.sort();
                addrs.dedup();
                Ok(addrs.iter().map(SocketAddr::to_string).collect())
            }
        }
    }

    /// The target as given.
    pub fn display(&self) -> String {
        match self {
            Self::Literal(a) => a.clone(),
            Self::Dns { host, port } => format!("dns:///{host}:{port}"),
        }
    }
}

/// How the pool connects and how long it waits.
#[derive(Debug, Clone)]
pub struct PoolOptions {
    /// Token and TLS for every replica. With TLS and a DNS target, the
    /// certificate is checked against the DNS name unless `tls_domain` is set.
    pub client: ClientOptions,
    /// A call still running after this is taken as a hung replica: the call
    /// runs again elsewhere and the replica is left out until it answers again.
    pub call_timeout: Duration,
    /// How long a batch waits for some replica to answer when none does,
    /// before it fails.
    pub wait_for_replicas: Duration,
    /// Attempts of one call (over all replicas) before the batch fails.
    pub max_attempts: u32,
}

impl Default for PoolOptions {
    fn default() -> Self {
        Self {
            client: ClientOptions { connect_timeout: Duration::from_secs(2), ..ClientOptions::default() },
            call_timeout: Duration::from_secs(300),
            wait_for_replicas: Duration::from_secs(60),
            max_attempts: 8,
        }
    }
}

#[derive(Debug)]
struct Replica {
    address: String,
    /// The index of the `--target` it came from.
    origin: usize,
    client: Option<Client>,
    /// Why it is out, for messages.
    last_error: Option<String>,
}

/// The replicas behind a run's `--target`s.
#[derive(Debug)]
pub struct Pool {
    specs: Vec<TargetSpec>,
    opts: PoolOptions,
    replicas: Vec<Replica>,
    resolved_once: bool,
}

/// Whether a failed call says the replica is gone, hung or draining (run
/// it again elsewhere) rather than that the request is wrong (fail). A
/// connection that breaks mid-call surfaces as Unknown or, when the server
/// closed it after a GOAWAY, as Internal (h2's NO_ERROR/INTERNAL_ERROR
/// resets); a server bug that is Internal every time still ends the batch
/// after [`PoolOptions::max_attempts`].
pub fn replica_fault(s: &Status) -> bool {
    matches!(
        s.code(),
        Code::Unavailable
            | Code::DeadlineExceeded
            | Code::Cancelled
            | Code::Unknown
            | Code::Internal
            | Code::Aborted
            | Code::ResourceExhausted
    )
}

/// Connects and asks for the server's info within the connect timeout: a
/// stopped process still accepts TCP connections, so only an answer counts.
async fn probe(address: &str, opts: &ClientOptions) -> Result<Client, String> {
    let c = Client::connect_with(address, opts).await?;
    let mut raw = c.raw();
    let ask = raw.get_server_info(pmtg_proto::proto::GetServerInfoRequest {});
    match tokio::time::timeout(opts.connect_timeout, ask).await {
        Ok(Ok(_)) => Ok(c),
        Ok(Err(s)) => Err(format!("{address}: GetServerInfo: {:?}: {}", s.code(), s.message())),
        Err(_) => {
            Err(format!("{address}: no answer to GetServerInfo within {:.0} s", opts.connect_timeout.as_secs_f64()))
        }
    }
}

impl Pool {
    /// Parses the targets, resolves them and connects to every replica that
    /// answers; fails only when none does within `wait_for_replicas`.
    pub async fn connect(targets: &[String], opts: PoolOptions) -> Result<Self, String> {
        if targets.is_empty() {
            return Err("no --target given".into());
        }
        let specs = targets.iter().map(|t| TargetSpec::parse(t)).collect::<Result<Vec<_>, _>>()?;
        let mut pool = Self { specs, opts, replicas: Vec::new(), resolved_once: false };
        pool.wait_until_up().await?;
        let all: Vec<String> = pool
            .replicas
            .iter()
            .map(|r| if r.client.is_some() { r.address.clone() } else { format!("{} (not answering)", r.address) })
            .collect();
        say(&format!("{} replica(s): {}", all.len(), all.join(", ")));
        Ok(pool)
    }

    /// The addresses in use (answering), for messages.
    pub fn up(&self) -> Vec<&str> {
        self.replicas.iter().filter(|r| r.client.is_some()).map(|r| r.address.as_str()).collect()
    }

    /// Re-resolves the DNS targets (new addresses join, vanished ones
    /// leave) and reconnects every replica that is out. Returns how many answer.
    pub async fn refresh(&mut self) -> usize {
        let mut wanted: Vec<(String, usize)> = Vec::new();
        for (origin, spec) in self.specs.iter().enumerate() {
            match spec.resolve().await {
                Ok(addrs) => wanted.extend(addrs.into_iter().map(|a| (a, origin))),
                Err(e) => {
                    // A name that does not resolve now keeps its last addresses.
                    say(&format!("warning: {e}; keeping its last known replicas"));
                    wanted.extend(
                        self.replicas.iter().filter(|r| r.origin == origin).map(|r| (r.address.clone(), origin)),
                    );
                }
            }
        }
        let known: Vec<String> = self.replicas.iter().map(|r| r.address.clone()).collect();
        let mut next: Vec<Replica> = Vec::with_capacity(wanted.len());
        for (address, origin) in wanted {
            if next.iter().any(|r| r.address == address) {
                continue;
            }
            let old = self.replicas.iter().position(|r| r.address == address).map(|i| self.replicas.swap_remove(i));
            next.push(old.unwrap_or(Replica { address, origin, client: None, last_error: None }));
        }
        for r in &self.replicas {
            say(&format!("replica {} left (no longer behind {})", r.address, self.specs[r.origin].display()));
        }
        for r in &mut next {
            if r.client.is_some() {
                continue;
            }
            let mut opts = self.opts.client.clone();
            if let (None, TargetSpec::Dns { host, .. }) = (&opts.tls_domain, &self.specs[r.origin]) {
                opts.tls_domain = Some(host.clone());
            }
            match probe(&r.address, &opts).await {
                Ok(c) => {
                    if r.last_error.take().is_some() {
                        say(&format!("replica {} is back", r.address));
                    }
                    r.client = Some(c);
                }
                Err(e) => r.last_error = Some(e),
            }
        }
        if self.resolved_once {
            for r in next.iter().filter(|r| !known.contains(&r.address)) {
                say(&format!("replica {} joined (behind {})", r.address, self.specs[r.origin].display()));
            }
        }
        self.replicas = next;
        self.resolved_once = true;
        self.up().len()
    }

    async fn wait_until_up(&mut self) -> Result<(), String> {
        let start = Instant::now();
        let mut pause = Duration::from_millis(250);
        loop {
            if self.refresh().await > 0 {
                return Ok(());
            }
            if start.elapsed() >= self.opts.wait_for_replicas {
                let why: Vec<String> = self
                    .replicas
                    .iter()
                    .map(|r| format!("{}: {}", r.address, r.last_error.as_deref().unwrap_or("not connected")))
                    .collect();
                let targets: Vec<String> = self.specs.iter().map(TargetSpec::display).collect();
                return Err(format!(
                    "--target {}: no replica answered within {:.0} s ({})",
                    targets.join(", "),
                    self.opts.wait_for_replicas.as_secs_f64(),
                    if why.is_empty() { "the names resolve to no address".to_owned() } else { why.join("; ") }
                ));
            }
            tokio::time::sleep(pause).await;
            pause = (pause * 2).min(Duration::from_secs(4));
        }
    }

    /// Runs `n` calls, `call(client, i)` for i in 0..n, spread round-robin
    /// over the replicas that answer, all in flight at once. A call that
    /// fails with a replica fault ([`replica_fault`]) or outlives the call
    /// timeout takes its replica out and runs again on another; any other
    /// error fails the batch. Results come back in call order.
    pub async fn run<T, F, Fut>(&mut self, n: usize, call: F) -> Result<Vec<T>, String>
    where
        T: Send + 'static,
        F: Fn(Client, usize) -> Fut,
        Fut: Future<Output = Result<T, Status>> + Send + 'static,
    {
        self.refresh().await;
        let mut pending: VecDeque<usize> = (0..n).collect();
        let mut attempts = vec![0u32; n];
        let mut out: Vec<Option<T>> = (0..n).map(|_| None).collect();
        let mut inflight = tokio::task::JoinSet::new();
        let mut next_replica = 0usize;
        let timeout = self.opts.call_timeout;
        loop {
            // With calls still in flight, let them settle first: they may fail too.
            if !pending.is_empty() && self.up().is_empty() && inflight.is_empty() {
                say(&format!(
                    "no replica answers; waiting up to {:.0} s for one",
                    self.opts.wait_for_replicas.as_secs_f64()
                ));
                self.wait_until_up().await?;
            }
            let up: Vec<usize> = (0..self.replicas.len()).filter(|&k| self.replicas[k].client.is_some()).collect();
            while !up.is_empty() {
                let Some(i) = pending.pop_front() else { break };
                let k = up[next_replica % up.len()];
                next_replica += 1;
                attempts[i] += 1;
                let client = self.replicas[k].client.clone().expect("an answering replica has a client");
                let address = self.replicas[k].address.clone();
                let fut = call(client, i);
                inflight.spawn(async move {
                    let r = match tokio::time::timeout(timeout, fut).await {
                        Ok(r) => r,
                        Err(_) => Err(Status::deadline_exceeded(format!(
                            "no answer within the call timeout of {:.0} s",
                            timeout.as_secs_f64()
                        ))),
                    };
                    (i, address, r)
                });
            }
            let Some(joined) = inflight.join_next().await else {
                if pending.is_empty() {
                    break;
                }
                continue;
            };
            let (i, address, r) = joined.map_err(|e| format!("a call task failed: {e}"))?;
            match r {
                Ok(v) => out[i] = Some(v),
                Err(s) if replica_fault(&s) => {
                    if let Some(rep) = self.replicas.iter_mut().find(|r| r.address == address)
                        && rep.client.is_some()
                    {
                        say(&format!(
                            "replica {address} lost ({:?}: {}); its calls run again on the others",
                            s.code(),
                            s.message()
                        ));
                        rep.client = None;
                        rep.last_error = Some(format!("{:?}: {}", s.code(), s.message()));
                    }
                    if attempts[i] >= self.opts.max_attempts {
                        return Err(format!(
                            "a call failed {} times on replicas that went away, the last on {address}: {:?}: {}",
                            attempts[i],
                            s.code(),
                            s.message()
                        ));
                    }
                    pending.push_back(i);
                }
                Err(s) => return Err(format!("{address}: {:?}: {}", s.code(), s.message())),
            }
        }
        out.into_iter().map(|r| r.ok_or_else(|| "a call returned no result".to_owned())).collect()
    }

    /// The first answering replica's client (for one-off calls like DescribeEnv).
    pub fn any(&self) -> Option<(&str, Client)> {
        self.replicas.iter().find_map(|r| r.client.clone().map(|c| (r.address.as_str(), c)))
    }
}

#[cfg(test)]
mod tests {
    use super::TargetSpec;

    #[test]
    fn targets_parse_as_grpc_names() {
        assert_eq!(TargetSpec::parse("127.0.0.1:50051").unwrap(), TargetSpec::Literal("127.0.0.1:50051".into()));
        assert_eq!(TargetSpec::parse("unix:/tmp/s.sock").unwrap(), TargetSpec::Literal("unix:/tmp/s.sock".into()));
        let dns = TargetSpec::Dns { host: "pmtg.ns.svc.cluster.local".into(), port: 50051 };
        assert_eq!(TargetSpec::parse("dns:///pmtg.ns.svc.cluster.local:50051").unwrap(), dns);
        assert_eq!(TargetSpec::parse("dns:pmtg.ns.svc.cluster.local:50051").unwrap(), dns);
        let e = TargetSpec::parse("dns://8.8.8.8/pmtg:50051").unwrap_err();
        assert!(e.contains("not supported"), "{e}");
        let e = TargetSpec::parse("dns:///pmtg").unwrap_err();
        assert!(e.contains("needs a port"), "{e}");
        let e = TargetSpec::parse("dns:///pmtg:99999").unwrap_err();
        assert!(e.contains("99999"), "{e}");
    }

    #[test]
    fn localhost_resolves_to_its_addresses() {
        let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
        let addrs = rt.block_on(TargetSpec::parse("dns:///localhost:50051").unwrap().resolve()).unwrap();
        assert!(addrs.iter().any(|a| a == "127.0.0.1:50051" || a == "[::1]:50051"), "{addrs:?}");
    }
}
