//! The same-host fast path: the server on a Unix domain socket, driven
//! through the same typed client as over TCP, with the same trajectories.

use std::os::unix::fs::{FileTypeExt, PermissionsExt};

use pmtg_core::{AutoresetMode, Overrides, SeedSpec, Value};
use pmtg_proto::client::Client;
use pmtg_server::{Listener, ServerConfig};
use pmtg_tests::TestServer;

/// Creates a 2-copy Minitaur session on `client`, resets and steps it; the
/// observations and rewards of every step.
async fn trajectory(client: &Client) -> Vec<Vec<f32>> {
    let cfg: Overrides = [("episode_seconds".to_owned(), Value::Number(0.2))].into_iter().collect();
    let mut s = client.create("minitaur", &cfg, 2, &SeedSpec::Base(5), AutoresetMode::NextStep).await.expect("create");
    let mut out = vec![s.reset(&SeedSpec::Continue, None).await.expect("reset").observations];
    for k in 0..25 {
        let a: Vec<f32> = (0..22).map(|i| ((i + k) % 5) as f32 * 0.02 - 0.04).collect();
        let r = s.step(&a).await.expect("step");
        out.push([r.observations, r.rewards].concat());
    }
    s.close().await.expect("close");
    out
}

#[tokio::test]
async fn a_unix_socket_serves_what_tcp_serves_and_is_cleaned_up() {
    let dir = std::env::temp_dir().join(format!("pmtg-unix-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("s.sock");
    let address = format!("unix:{}", path.display());
    let listener = Listener::bind(&address).await.expect("bind the socket");
    assert_eq!(listener.address().unwrap(), address);
    let meta = std::fs::symlink_metadata(&path).unwrap();
    assert!(meta.file_type().is_socket());
    assert_eq!(meta.permissions().mode() & 0o777, 0o600, "owner-only socket");
    // A live server's socket is not taken over.
    let again = Listener::bind(&address).await.unwrap_err().to_string();
    assert!(again.contains("a server is listening there"), "{again}");

    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(pmtg_server::run(
        listener,
        async {
            let _ = rx.await;
        },
        ServerConfig::default(),
    ));
    let unix = Client::connect(&address).await.expect("connect over the socket");
    let also = Client::connect(&format!("unix://{}", path.display())).await.expect("unix:// form");
    let tcp_server = TestServer::start(Default::default()).await;
    let tcp = tcp_server.client().await;
    assert_eq!(trajectory(&unix).await, trajectory(&tcp).await, "the transport does not change a trajectory");
    assert_eq!(also.describe("figure-eight", &Overrides::new()).await.unwrap().1.action.dim(), 4);

    let _ = tx.send(());
    server.await.unwrap().expect("server stops cleanly");
    assert!(!path.exists(), "the socket file is removed at shutdown");
    // A stale socket file (its server gone without cleaning up) is replaced.
    let stale = std::os::unix::net::UnixListener::bind(&path).unwrap();
    drop(stale);
    assert!(path.exists());
    let l = Listener::bind(&address).await.expect("a stale socket is replaced");
    drop(l);
    std::fs::remove_file(&path).unwrap();
    std::fs::write(&path, b"not a socket").unwrap();
    let e = Listener::bind(&address).await.unwrap_err().to_string();
    assert!(e.contains("the path exists and is not a socket"), "{e}");
    assert_eq!(std::fs::read(&path).unwrap(), b"not a socket", "a regular file is never removed");
    let missing = Client::connect(&format!("unix:{}", dir.join("none.sock").display())).await.unwrap_err();
    assert!(missing.contains("none.sock"), "{missing}");
    tcp_server.stop().await;
    std::fs::remove_dir_all(&dir).ok();
}
