//! `pmtg_client._native`: a fast transport for the Python client.
//!
//! Python builds and parses the `pmtg.v1` messages with its generated stubs;
//! this module only moves the serialized bytes. Session calls (create, reset,
//! step, close) travel on one bidirectional `Session` stream per channel, the
//! discovery calls as unary RPCs. Every call has a deadline. The GIL is
//! released while a call is in flight, and the call runs on the calling
//! thread itself (a current-thread runtime; [`Driver`]).
//!
//! A failed call raises `NativeRpcError(code, message)` with the gRPC status
//! code number; the Python side maps it to its typed exceptions. A stream
//! that breaks (server gone) or a call that misses its deadline drops the
//! stream, and with it the sessions bound to it.

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use pmtg_proto::client::{ClientOptions, RawClient, connect_channel, raw_client};
use pmtg_proto::proto;
use prost::Message;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use tokio::sync::mpsc;
use tokio_stream::wrappers::ReceiverStream;
use tonic::{Code, Status, Streaming};

pyo3::create_exception!(_native, NativeRpcError, PyException, "A failed RPC: args are (code, message).");

struct Stream {
    tx: mpsc::Sender<proto::SessionRequest>,
    responses: Streaming<proto::SessionResponse>,
}

/// Idle time after which the background thread takes over driving the
/// connection (pings, GOAWAY) until the next call.
const IDLE_AFTER: Duration = Duration::from_millis(100);

/// A current-thread tokio runtime driven by whoever needs it: the calling
/// Python thread during a call (the call's future, the HTTP/2 connection
/// task and the socket all run on that thread: no hand-off to a worker
/// thread and back, which cost most of a call), and a background thread
/// once the connection has been idle for [`IDLE_AFTER`], so that the server's
/// pings and a graceful shutdown's GOAWAY are answered between calls.
struct Driver {
    rt: tokio::runtime::Runtime,
    /// Held by the thread inside `rt.block_on`.
    core: Mutex<()>,
    /// Calls waiting for or holding the core.
    wanted: AtomicUsize,
    /// When the last call ended (nanoseconds since `epoch`).
    last: AtomicU64,
    /// A running average of the calls' durations (nanoseconds; 0: no call yet).
    typical: AtomicU64,
    /// `PMTG_NATIVE_SPIN_US`, if set.
    fixed_spin: Option<Duration>,
    epoch: Instant,
    /// Tells the idle driver to give the core back.
    release: tokio::sync::Notify,
    stop: AtomicBool,
}

impl Driver {
    fn run<F: std::future::Future>(&self, fut: F) -> F::Output {
        self.wanted.fetch_add(1, Ordering::SeqCst);
        self.release.notify_one();
        let guard = self.core.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let began = Instant::now();
        let spin =
            self.fixed_spin.unwrap_or_else(|| spin_for(Duration::from_nanos(self.typical.load(Ordering::Relaxed))));
        let out = self.rt.block_on(pmtg_proto::spin::spin_then_park(fut, spin));
        // The typical call: an average over about the last 8, each counted
        // at most twice the longest spin (a reset's 15 ms does not stop the
        // next steps' spin).
        let took = began.elapsed().min(2 * SPIN_MAX).as_nanos() as u64;
        let typical = self.typical.load(Ordering::Relaxed);
        self.typical.store(if typical == 0 { took } else { typical - typical / 8 + took / 8 }, Ordering::Relaxed);
        self.last.store(self.epoch.elapsed().as_nanos() as u64, Ordering::SeqCst);
        self.wanted.fetch_sub(1, Ordering::SeqCst);
        drop(guard);
        out
    }

    /// The background thread: drives the runtime while no call does.
    fn idle_loop(&self) {
        while !self.stop.load(Ordering::SeqCst) {
            let since = self.epoch.elapsed().saturating_sub(Duration::from_nanos(self.last.load(Ordering::SeqCst)));
            if self.wanted.load(Ordering::SeqCst) > 0 || since < IDLE_AFTER {
                std::thread::sleep(IDLE_AFTER.saturating_sub(since).max(Duration::from_millis(5)));
                continue;
            }
            let guard = self.core.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            if self.wanted.load(Ordering::SeqCst) == 0 && !self.stop.load(Ordering::SeqCst) {
                self.rt.block_on(async {
                    tokio::select! {
                        () = self.release.notified() => {}
                        () = tokio::time::sleep(Duration::from_millis(500)) => {}
                    }
                });
            }
            drop(guard);
        }
    }
}

/// How long a call polls for its answer before the thread sleeps
/// ([`pmtg_proto::spin`]), at least: calls that typically take longer (a
/// one-copy physics step, ~0.4 ms) spin a quarter longer than typical, up to
/// [`SPIN_MAX`]. Longer calls (a batch stepped on every core) get the
/// minimum, so the client's spin does not take a core from the server.
/// `PMTG_NATIVE_SPIN_US` fixes the spin instead (0: never spin).
const SPIN_MIN: Duration = Duration::from_micros(300);
/// The longest spin (for calls that typically take up to [`SPIN_TYPICAL_MAX`]).
const SPIN_MAX: Duration = Duration::from_micros(1000);
/// Calls typically longer than this spin only [`SPIN_MIN`].
const SPIN_TYPICAL_MAX: Duration = Duration::from_micros(750);

/// The spin for a channel whose calls typically take `typical`.
fn spin_for(typical: Duration) -> Duration {
    if typical > SPIN_TYPICAL_MAX {
        SPIN_MIN
    } else {
        (typical + typical / 4 + Duration::from_micros(50)).clamp(SPIN_MIN, SPIN_MAX)
    }
}

#[cfg(test)]
mod tests {
    use super::{SPIN_MAX, SPIN_MIN, spin_for};
    use std::time::Duration;

    #[test]
    fn spins_through_moderate_calls_only() {
        let us = Duration::from_micros;
        assert_eq!(spin_for(us(0)), SPIN_MIN);
        assert_eq!(spin_for(us(40)), SPIN_MIN);
        assert_eq!(spin_for(us(400)), us(550));
        assert_eq!(spin_for(us(750)), Duration::from_nanos(987_500));
        assert!(spin_for(us(750)) <= SPIN_MAX);
        assert_eq!(spin_for(us(751)), SPIN_MIN);
        assert_eq!(spin_for(us(5000)), SPIN_MIN);
    }
}

/// One connection to a pmtg server.
#[pyclass(module = "pmtg_client._native")]
struct Channel {
    driver: Arc<Driver>,
    idle: Option<std::thread::JoinHandle<()>>,
    client: RawClient,
    stream: Option<Stream>,
    target: String,
}

impl Drop for Channel {
    fn drop(&mut self) {
        self.stream = None;
        self.driver.stop.store(true, Ordering::SeqCst);
        self.driver.release.notify_one();
        if let Some(t) = self.idle.take() {
            let _ = t.join();
        }
    }
}

type CallResult = Result<Vec<u8>, Status>;

fn decode<M: Message + Default>(bytes: &[u8]) -> Result<M, Status> {
    M::decode(bytes).map_err(|e| Status::invalid_argument(format!("request does not decode: {e}")))
}

fn unavailable(target: &str, what: impl std::fmt::Display) -> Status {
    Status::unavailable(format!("pmtg server at {target}: {what}"))
}

impl Channel {
    async fn unary(client: &mut RawClient, method: &str, req: &[u8]) -> CallResult {
        Ok(match method {
            "GetServerInfo" => {
                client.get_server_info(decode::<proto::GetServerInfoRequest>(req)?).await?.into_inner().encode_to_vec()
            }
            "ListEnvs" => client.list_envs(decode::<proto::ListEnvsRequest>(req)?).await?.into_inner().encode_to_vec(),
            "DescribeEnv" => {
                client.describe_env(decode::<proto::DescribeEnvRequest>(req)?).await?.into_inner().encode_to_vec()
            }
            "SaveSnapshot" => {
                client.save_snapshot(decode::<proto::SaveSnapshotRequest>(req)?).await?.into_inner().encode_to_vec()
            }
            "ListSuites" => {
                client.list_suites(decode::<proto::ListSuitesRequest>(req)?).await?.into_inner().encode_to_vec()
            }
            "Render" => client.render(decode::<proto::RenderRequest>(req)?).await?.into_inner().encode_to_vec(),
            "RestoreSnapshot" => client
                .restore_snapshot(decode::<proto::RestoreSnapshotRequest>(req)?)
                .await?
                .into_inner()
                .encode_to_vec(),
            other => return Err(Status::unimplemented(format!("method {other:?} is not a pmtg.v1 unary call"))),
        })
    }

    fn session_request(method: &str, req: &[u8]) -> Result<proto::session_request::Request, Status> {
        use proto::session_request::Request as Rq;
        Ok(match method {
            "CreateSession" => Rq::Create(decode(req)?),
            "Reset" => Rq::Reset(decode(req)?),
            "Step" => Rq::Step(decode(req)?),
            "CloseSession" => Rq::Close(decode(req)?),
            "StartEvaluation" => Rq::StartEvaluation(decode(req)?),
            "EvaluationStep" => Rq::EvaluationStep(decode(req)?),
            other => return Err(Status::unimplemented(format!("method {other:?} is not a pmtg.v1 call"))),
        })
    }

    /// One request on the session stream. `Err(Ok(status))` is the server's
    /// answer to a bad request (the stream stays usable); `Err(Err(status))`
    /// is a broken stream.
    async fn on_stream(
        client: &mut RawClient,
        slot: &mut Option<Stream>,
        target: &str,
        request: proto::session_request::Request,
    ) -> Result<Vec<u8>, Result<Status, Status>> {
        use proto::session_response::Response as Rs;
        if slot.is_none() {
            let (tx, rx) = mpsc::channel(4);
            let responses = client
                .session(ReceiverStream::new(rx))
                .await
                .map_err(|s| Err(if s.code() == Code::Unavailable { unavailable(target, s.message()) } else { s }))?
                .into_inner();
            *slot = Some(Stream { tx, responses });
        }
        let stream = slot.as_mut().expect("stream just opened");
        stream
            .tx
            .send(proto::SessionRequest { request: Some(request) })
            .await
            .map_err(|_| Err(unavailable(target, "session stream closed")))?;
        let resp = match stream.responses.message().await {
            Ok(Some(r)) => r,
            Ok(None) => return Err(Err(unavailable(target, "session stream ended"))),
            Err(s) => return Err(Err(unavailable(target, s.message()))),
        };
        match resp.response {
            Some(Rs::Create(r)) => Ok(r.encode_to_vec()),
            Some(Rs::Reset(r)) => Ok(r.encode_to_vec()),
            Some(Rs::Step(r)) => Ok(r.encode_to_vec()),
            Some(Rs::Close(r)) => Ok(r.encode_to_vec()),
            Some(Rs::StartEvaluation(r)) => Ok(r.encode_to_vec()),
            Some(Rs::EvaluationStep(r)) => Ok(r.encode_to_vec()),
            Some(Rs::Error(e)) => Err(Ok(Status::new(Code::from(e.code), e.message))),
            None => Err(Err(Status::data_loss("empty session response"))),
        }
    }
}

fn raise(status: Status) -> PyErr {
    NativeRpcError::new_err((status.code() as i32, status.message().to_owned()))
}

#[pymethods]
impl Channel {
    /// Connects to `target` ("HOST:PORT"), waiting at most `connect_timeout`
    /// seconds; `token` is sent as `authorization: Bearer <token>`; with
    /// `tls_ca_pem` the connection is TLS, trusting that PEM certificate, and
    /// `tls_domain` overrides the name checked against it.
    #[new]
    #[pyo3(signature = (target, connect_timeout, token=None, tls_ca_pem=None, tls_domain=None))]
    fn new(
        py: Python<'_>,
        target: String,
        connect_timeout: f64,
        token: Option<String>,
        tls_ca_pem: Option<Vec<u8>>,
        tls_domain: Option<String>,
    ) -> PyResult<Self> {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(|e| PyException::new_err(format!("tokio runtime: {e}")))?;
        let driver = Arc::new(Driver {
            rt,
            core: Mutex::new(()),
            wanted: AtomicUsize::new(0),
            last: AtomicU64::new(0),
            typical: AtomicU64::new(0),
            fixed_spin: std::env::var("PMTG_NATIVE_SPIN_US")
                .ok()
                .and_then(|v| v.trim().parse().ok())
                .map(Duration::from_micros),
            epoch: Instant::now(),
            release: tokio::sync::Notify::new(),
            stop: AtomicBool::new(false),
        });
        let opts = ClientOptions {
            token,
            tls_ca_pem,
            tls_domain,
            connect_timeout: Duration::from_secs_f64(connect_timeout.max(0.0)),
            ..ClientOptions::default()
        };
        let client = py.detach(|| {
            driver.run(async {
                let channel = connect_channel(&target, &opts)
                    .await
                    .map_err(|e| unavailable(&target, format!("cannot connect within {connect_timeout} s ({e})")))?;
                raw_client(channel, &opts).map_err(Status::invalid_argument)
            })
        });
        let client = client.map_err(raise)?;
        let d = driver.clone();
        let idle = std::thread::Builder::new()
            .name("pmtg-native-idle".into())
            .spawn(move || d.idle_loop())
            .map_err(|e| PyException::new_err(format!("idle driver thread: {e}")))?;
        Ok(Self { driver, idle: Some(idle), client, stream: None, target })
    }

    /// Sends the serialized request of `method` and returns the serialized response.
    fn call<'py>(
        &mut self,
        py: Python<'py>,
        method: &str,
        request: &[u8],
        timeout: f64,
    ) -> PyResult<Bound<'py, PyBytes>> {
        let deadline = Duration::from_secs_f64(timeout.max(0.0));
        let Self { driver, client, stream, target, .. } = self;
        let result: CallResult = py.detach(|| {
            driver.run(async {
                match method {
                    "GetServerInfo" | "ListEnvs" | "DescribeEnv" | "SaveSnapshot" | "RestoreSnapshot"
                    | "ListSuites" | "Render" => tokio::time::timeout(deadline, Self::unary(client, method, request))
                        .await
                        .unwrap_or_else(|_| Err(Status::deadline_exceeded(format!("{method} exceeded {timeout} s")))),
                    _ => {
                        let req = Self::session_request(method, request)?;
                        match tokio::time::timeout(deadline, Self::on_stream(client, stream, target, req)).await {
                            Ok(Ok(bytes)) => Ok(bytes),
                            Ok(Err(Ok(answer))) => Err(answer),
                            Ok(Err(Err(broken))) => {
                                *stream = None;
                                Err(broken)
                            }
                            Err(_) => {
                                // The answer may still arrive later and would be mis-paired: drop the stream.
                                *stream = None;
                                Err(Status::deadline_exceeded(format!(
                                    "{method} exceeded {timeout} s; the session stream was closed"
                                )))
                            }
                        }
                    }
                }
            })
        });
        result.map(|bytes| PyBytes::new(py, &bytes)).map_err(raise)
    }

    /// Closes the session stream (its sessions close on the server).
    fn close(&mut self, py: Python<'_>) {
        self.stream = None;
        // Nothing drives the connection between calls for a moment: let it
        // send the stream's end now, so the server closes its sessions at once.
        let driver = &self.driver;
        py.detach(|| {
            driver.run(async {
                for _ in 0..16 {
                    tokio::task::yield_now().await;
                }
            })
        });
    }
}

#[pymodule]
fn pmtg_client_native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Channel>()?;
    m.add("NativeRpcError", m.py().get_type::<NativeRpcError>())?;
    Ok(())
}
