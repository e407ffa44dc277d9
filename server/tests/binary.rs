//! The `pmtg-server` binary: port 0 prints the bound address first, it
//! serves, and SIGTERM stops it promptly.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use pmtg_core::{AutoresetMode, Overrides, SeedSpec};
use pmtg_proto::client::Client;

#[test]
fn binary_prints_its_address_serves_and_stops_on_sigterm() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_pmtg-server"))
        .args(["--listen", "127.0.0.1:0"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn pmtg-server");
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
    let addr: std::net::SocketAddr = line.trim().parse().unwrap_or_else(|e| panic!("first line {line:?}: {e}"));
    assert!(addr.ip().is_loopback() && addr.port() != 0);

    let rt = tokio::runtime::Runtime::new().unwrap();
    rt.block_on(async {
        let c = Client::connect(&addr.to_string()).await.unwrap();
        let mut s =
            c.create("figure-eight", &Overrides::new(), 1, &SeedSpec::Base(0), AutoresetMode::NextStep).await.unwrap();
        s.reset(&SeedSpec::Continue, None).await.unwrap();
        s.step(&[0.0; 4]).await.unwrap();
    });

    let pid = child.id().to_string();
    assert!(Command::new("kill").args(["-TERM", &pid]).status().unwrap().success());
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            assert!(status.success(), "exit status {status:?}");
            break;
        }
        assert!(start.elapsed() < Duration::from_secs(15), "server did not stop after SIGTERM");
        std::thread::sleep(Duration::from_millis(20));
    }
}
