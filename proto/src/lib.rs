//! `pmtg-proto`: the `pmtg.v1` API as Rust: the generated messages and
//! service stubs, the byte codecs and conversions to `pmtg-core`'s domain
//! types, and a typed client.
//!
//! Clients (the ARS trainer, the Python extension, load tools) link this
//! crate and `pmtg-core`, never the server or the physics.

pub mod client;
pub mod codec;
pub mod spin;
pub mod status;

pub use codec::{decode_f32, encode_f32};

/// Protocol version spoken by this build ("MAJOR.MINOR").
pub const PROTOCOL_VERSION: &str = "1.4";

/// The generated `pmtg.v1` messages, server and client.
#[allow(missing_docs, missing_debug_implementations, clippy::all)]
pub mod proto {
    tonic::include_proto!("pmtg.v1");
    /// The encoded file descriptor set of `proto/pmtg/v1` (for reflection).
    pub const FILE_DESCRIPTOR_SET: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/pmtg_v1_descriptor.bin"));
}
