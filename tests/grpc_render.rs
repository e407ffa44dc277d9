//! Render over gRPC through the real client: frames of both envs, every
//! refusal with its code and a message naming the field and the bound, and
//! a session left as it was (another client's session too) while frames are
//! drawn, big ones included.

use pmtg_core::config::Overrides;
use pmtg_core::{AutoresetMode, SeedSpec};
use pmtg_proto::proto;
use pmtg_server::Limits;
use pmtg_tests::TestServer;
use tonic::Code;

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[tokio::test]
async fn frames_of_both_envs_and_every_refusal_names_the_field_and_the_bound() {
    let s = TestServer::start(Limits::default()).await;
    let c = s.client().await;
    for env in ["figure-eight", "minitaur"] {
        let mut a = c.create(env, &Overrides::new(), 2, &SeedSpec::Base(1), AutoresetMode::NextStep).await.unwrap();
        let e = a.render(&[], 64, 48).await.unwrap_err();
        assert_eq!(e.code(), Code::FailedPrecondition, "{env}: {e:?}");
        assert!(e.message().contains("render called before reset"), "{}", e.message());
        a.reset(&SeedSpec::Continue, None).await.unwrap();
        let frames = a.render(&[], 64, 48).await.unwrap();
        assert_eq!(frames.len(), 2);
        assert!(frames.iter().all(|f| f.len() == 64 * 48 * 3));
        let one = a.render(&[1], 17, 1920).await.unwrap();
        assert_eq!(one.len(), 1);
        assert_eq!(one[0].len(), 17 * 1920 * 3);
        for (idx, w, h, words) in [
            (vec![], 15, 48, vec!["width", "15", "[16, 1920]"]),
            (vec![], 64, 1921, vec!["height", "1921", "[16, 1920]"]),
            (vec![0, 1], 1920, 1200, vec!["width", "4608000", "4194304", "env_indices"]),
            (vec![0, 2], 64, 48, vec!["env_indices[1]", "2 is not a copy", "num_envs = 2"]),
        ] {
            let e = a.render(&idx, w, h).await.unwrap_err();
            assert_eq!(e.code(), Code::InvalidArgument, "{env} {w}x{h} {idx:?}: {e:?}");
            for word in words {
                assert!(e.message().contains(word), "{env}: {word:?} not in {:?}", e.message());
            }
        }
    }
    let mut raw = c.raw();
    let e = raw
        .render(proto::RenderRequest { session_id: "nope".into(), env_indices: vec![], width: 64, height: 64 })
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::NotFound);
    s.stop().await;
}

#[tokio::test]
async fn rendering_leaves_its_session_and_others_as_they_were() {
    let s = TestServer::start(Limits::default()).await;
    let c = s.client().await;
    let zero = vec![0.0f32; 11];
    let run = |render: bool| {
        let c = c.clone();
        let zero = zero.clone();
        async move {
            let mut a =
                c.create("minitaur", &Overrides::new(), 1, &SeedSpec::Base(5), AutoresetMode::NextStep).await.unwrap();
            a.reset(&SeedSpec::Continue, None).await.unwrap();
            let mut trace = Vec::new();
            for _ in 0..30 {
                if render {
                    // Big frames, from a second client at the same time.
                    let mut raw = c.raw();
                    let req = proto::RenderRequest {
                        session_id: a.id().to_owned(),
                        env_indices: vec![],
                        width: 1280,
                        height: 960,
                    };
                    let big = tokio::spawn(async move { raw.render(req).await.map(|r| r.into_inner().frames.len()) });
                    trace.extend(bits(&a.step(&zero).await.unwrap().observations));
                    assert_eq!(big.await.unwrap().unwrap(), 1);
                } else {
                    trace.extend(bits(&a.step(&zero).await.unwrap().observations));
                }
            }
            trace
        }
    };
    let other = tokio::spawn(run(false));
    let (rendered, plain) = tokio::join!(run(true), run(false));
    assert_eq!(rendered, plain, "rendering changed the episode");
    assert_eq!(other.await.unwrap(), plain, "another session changed while frames were drawn");
    s.stop().await;
}
