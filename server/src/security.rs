//! Optional bearer-token authentication and TLS settings.
//!
//! The token is checked by a tonic interceptor on the `pmtg.v1` service and
//! on reflection; the health service stays open so that load balancers and
//! orchestrators can probe the server without the secret. The token never
//! comes from the command line (it would show in `ps`): the binary reads it
//! from a file or an environment variable.

use tonic::{Request, Status};

pub use pmtg_proto::client::AUTH_HEADER;

/// Checks `authorization: Bearer <token>` against the configured token.
#[derive(Clone)]
pub struct BearerAuth {
    expected: Option<Vec<u8>>,
}

impl std::fmt::Debug for BearerAuth {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BearerAuth").field("enabled", &self.expected.is_some()).finish()
    }
}

/// Compares without an early exit, so timing does not reveal how much of a guess was right.
fn constant_time_eq(a: &[u8], b: &[u8]) -> bool {
    let mut diff = a.len() ^ b.len();
    for (i, x) in a.iter().enumerate() {
        diff |= usize::from(x ^ b.get(i).copied().unwrap_or(0));
    }
    diff == 0
}

impl BearerAuth {
    /// `None`: every call passes.
    pub fn new(token: Option<&str>) -> Self {
        Self { expected: token.map(|t| t.as_bytes().to_vec()) }
    }

    /// UNAUTHENTICATED unless the request carries the token.
    #[allow(clippy::result_large_err)]
    pub fn check(&self, req: Request<()>) -> Result<Request<()>, Status> {
        let Some(expected) = &self.expected else { return Ok(req) };
        let Some(value) = req.metadata().get(AUTH_HEADER) else {
            return Err(Status::unauthenticated(
                "missing credentials: this server requires the metadata 'authorization: Bearer <token>'",
            ));
        };
        let given = value.as_bytes().strip_prefix(b"Bearer ").unwrap_or(b"");
        if constant_time_eq(given, expected) {
            Ok(req)
        } else {
            Err(Status::unauthenticated("invalid bearer token in the 'authorization' metadata"))
        }
    }
}

/// Reads a token: the first line of a file, trimmed; it must not be empty.
pub fn read_token_file(path: &std::path::Path) -> Result<String, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("token file {}: {e}", path.display()))?;
    let token = text.lines().next().unwrap_or("").trim().to_owned();
    validate_token(&token).map_err(|e| format!("token file {}: {e}", path.display()))?;
    Ok(token)
}

/// A usable token: at least 16 visible ASCII characters.
pub fn validate_token(token: &str) -> Result<(), String> {
    if token.len() < 16 {
        return Err(format!("the token has {} characters; use at least 16", token.len()));
    }
    if !token.bytes().all(|b| b.is_ascii_graphic()) {
        return Err("the token must be visible ASCII (no spaces or control characters)".into());
    }
    Ok(())
}

/// PEM certificate chain and private key of the server.
#[derive(Clone)]
pub struct TlsIdentity {
    /// Certificate chain (PEM).
    pub cert_pem: Vec<u8>,
    /// Private key (PEM).
    pub key_pem: Vec<u8>,
}

impl std::fmt::Debug for TlsIdentity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TlsIdentity").field("cert_pem_bytes", &self.cert_pem.len()).finish_non_exhaustive()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_are_compared_whole() {
        let auth = BearerAuth::new(Some("0123456789abcdef"));
        let with = |v: &str| {
            let mut r = Request::new(());
            r.metadata_mut().insert(AUTH_HEADER, v.parse().unwrap());
            auth.check(r).map(|_| ()).map_err(|s| (s.code(), s.message().to_owned()))
        };
        assert!(with("Bearer 0123456789abcdef").is_ok());
        for bad in ["Bearer 0123456789abcde", "Bearer 0123456789abcdefX", "0123456789abcdef", "Bearer "] {
            assert_eq!(with(bad).unwrap_err().0, tonic::Code::Unauthenticated, "{bad}");
        }
        let missing = auth.check(Request::new(())).unwrap_err();
        assert!(missing.message().contains("authorization: Bearer"), "{}", missing.message());
        assert!(BearerAuth::new(None).check(Request::new(())).is_ok());
        assert!(validate_token("short").is_err() && validate_token("sixteen chars ok").is_err());
        assert!(validate_token("0123456789abcdef").is_ok());
    }
}
