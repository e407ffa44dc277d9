//! Authentication, TLS and message-size limits through the real client.

use pmtg_core::{AutoresetMode, Overrides, SeedSpec};
use pmtg_proto::client::{Client, ClientOptions};
use pmtg_proto::proto;
use pmtg_server::security::TlsIdentity;
use pmtg_server::{Limits, ServerConfig};
use pmtg_tests::TestServer;
use tonic::Code;

const TOKEN: &str = "s3cret-token-0123456789";

fn with_token(token: Option<&str>) -> ClientOptions {
    ClientOptions { token: token.map(str::to_owned), ..ClientOptions::default() }
}

async fn health_status(channel: tonic::transport::Channel) -> i32 {
    let mut health = tonic_health::pb::health_client::HealthClient::new(channel);
    health
        .check(tonic_health::pb::HealthCheckRequest { service: "pmtg.v1.EnvService".into() })
        .await
        .expect("health is open without a token")
        .into_inner()
        .status
}

#[tokio::test]
async fn a_token_server_refuses_missing_and_wrong_tokens_but_not_health() {
    let s = TestServer::start_with(ServerConfig { auth_token: Some(TOKEN.into()), ..ServerConfig::default() }).await;
    let target = s.addr.to_string();
    for (token, words) in [(None, "missing credentials"), (Some("wrong-token-but-long-enough"), "invalid bearer token")]
    {
        let c = Client::connect_with(&target, &with_token(token)).await.unwrap();
        let e = c.raw().list_envs(proto::ListEnvsRequest {}).await.unwrap_err();
        assert_eq!(e.code(), Code::Unauthenticated, "{e:?}");
        assert!(e.message().contains(words), "{}", e.message());
        let e = c.create("figure-eight", &Overrides::new(), 1, &SeedSpec::Base(0), AutoresetMode::Disabled).await;
        assert_eq!(e.unwrap_err().code(), Code::Unauthenticated);
        let e = c.stream().await.unwrap_err();
        assert_eq!(e.code(), Code::Unauthenticated);
    }
    // Reflection is behind the token too (it lists the API).
    let channel = tonic::transport::Endpoint::from_shared(format!("http://{target}")).unwrap().connect().await.unwrap();
    assert_eq!(health_status(channel.clone()).await, 1, "SERVING");
    use tonic_reflection::pb::v1::{
        ServerReflectionRequest, server_reflection_client::ServerReflectionClient,
        server_reflection_request::MessageRequest,
    };
    let req = ServerReflectionRequest {
        host: String::new(),
        message_request: Some(MessageRequest::ListServices(String::new())),
    };
    let e = ServerReflectionClient::new(channel).server_reflection_info(tokio_stream::iter([req])).await.unwrap_err();
    assert_eq!(e.code(), Code::Unauthenticated);

    // The right token works for unary calls and the stream.
    let c = Client::connect_with(&target, &with_token(Some(TOKEN))).await.unwrap();
    let mut sess =
        c.create("figure-eight", &Overrides::new(), 2, &SeedSpec::Base(0), AutoresetMode::Disabled).await.unwrap();
    sess.reset(&SeedSpec::Base(1), None).await.unwrap();
    sess.step(&[0.0; 8]).await.unwrap();
    let mut stream = c.stream().await.unwrap();
    let create = proto::session_request::Request::Create(pmtg_proto::client::create_request(
        "figure-eight",
        &Overrides::new(),
        1,
        &SeedSpec::Base(0),
        AutoresetMode::NextStep,
    ));
    assert!(matches!(stream.call(create).await.unwrap(), proto::session_response::Response::Create(_)));
    s.stop().await;
}

#[tokio::test]
async fn the_token_must_be_long_enough() {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let r =
        pmtg_server::run(listener, async {}, ServerConfig { auth_token: Some("short".into()), ..Default::default() })
            .await;
    assert!(r.unwrap_err().to_string().contains("at least 16"));
}

fn self_signed() -> (Vec<u8>, Vec<u8>) {
    let key = rcgen::KeyPair::generate().unwrap();
    let params = rcgen::CertificateParams::new(vec!["localhost".to_owned()]).unwrap();
    let cert = params.self_signed(&key).unwrap();
    (cert.pem().into_bytes(), key.serialize_pem().into_bytes())
}

#[tokio::test]
async fn tls_with_a_self_signed_certificate() {
    let (cert, key) = self_signed();
    let s = TestServer::start_with(ServerConfig {
        tls: Some(TlsIdentity { cert_pem: cert.clone(), key_pem: key }),
        auth_token: Some(TOKEN.into()),
        ..ServerConfig::default()
    })
    .await;
    let target = format!("localhost:{}", s.addr.port());
    let opts = ClientOptions { tls_ca_pem: Some(cert.clone()), ..with_token(Some(TOKEN)) };
    let c = Client::connect_with(&target, &opts).await.unwrap();
    let mut sess =
        c.create("figure-eight", &Overrides::new(), 1, &SeedSpec::Base(0), AutoresetMode::Disabled).await.unwrap();
    sess.reset(&SeedSpec::Base(3), None).await.unwrap();
    let out = sess.step(&[0.1, 0.1, 0.5, 0.5]).await.unwrap();
    assert_eq!(out.rewards.len(), 1);

    // A plaintext client cannot talk to it.
    let plain = Client::connect(&target).await;
    let failed = match plain {
        Err(_) => true,
        Ok(c) => c.raw().list_envs(proto::ListEnvsRequest {}).await.is_err(),
    };
    assert!(failed, "a plaintext client got through to a TLS server");
    // A client that trusts another certificate refuses the server.
    let (other, _) = self_signed();
    let wrong = ClientOptions { tls_ca_pem: Some(other), ..with_token(Some(TOKEN)) };
    let e = Client::connect_with(&target, &wrong).await.unwrap_err();
    assert!(e.to_lowercase().contains("certificate") || e.contains("invalid peer"), "{e}");
    s.stop().await;
}

#[tokio::test]
async fn an_oversized_request_is_resource_exhausted_and_the_session_is_unchanged() {
    let limits = Limits { max_message_bytes: 64 * 1024, ..Limits::default() };
    let s = TestServer::start(limits).await;
    let c = s.client().await;
    let mut sess =
        c.create("figure-eight", &Overrides::new(), 1, &SeedSpec::Base(0), AutoresetMode::Disabled).await.unwrap();
    sess.reset(&SeedSpec::Base(0), None).await.unwrap();
    let big = vec![0.0f32; 32 * 1024]; // 128 KiB of actions
    let e = sess.step(&big).await.unwrap_err();
    assert_eq!(e.code(), Code::ResourceExhausted, "{e:?}");
    assert!(e.message().contains("message length too large") || e.message().contains("65536"), "{}", e.message());
    // The session is still at step 0: the next (valid) step is its first.
    let mut twin =
        c.create("figure-eight", &Overrides::new(), 1, &SeedSpec::Base(0), AutoresetMode::Disabled).await.unwrap();
    twin.reset(&SeedSpec::Base(0), None).await.unwrap();
    let a = [0.2f32, -0.1, 0.5, 0.5];
    let (x, y) = (sess.step(&a).await.unwrap(), twin.step(&a).await.unwrap());
    assert_eq!(x.observations, y.observations);
    assert_eq!(x.rewards, y.rewards);
    s.stop().await;
}
