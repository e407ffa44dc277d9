//! Compiles `proto/pmtg/v1/*.proto` with protox (a pure-Rust protoc, so no
//! system protoc is needed), writes the file descriptor set for gRPC
//! reflection, and generates the tonic/prost code into OUT_DIR.

use std::path::PathBuf;

use prost::Message;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let proto_root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR")?);
    println!("cargo:rerun-if-changed={}", proto_root.join("pmtg").display());
    let fds = protox::compile(["pmtg/v1/env.proto"], [&proto_root])?;
    let out = PathBuf::from(std::env::var("OUT_DIR")?);
    std::fs::write(out.join("pmtg_v1_descriptor.bin"), fds.encode_to_vec())?;
    tonic_prost_build::configure().compile_fds(fds)?;
    Ok(())
}
