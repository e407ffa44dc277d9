//! The environment contract through the real server and client, for every
//! environment and controller, and remote == in-process, bit for bit.

use pmtg_core::contract::{self, ContractOptions, LocalTarget};
use pmtg_tests::GrpcTarget;

#[test]
fn every_env_passes_the_contract_over_grpc_and_matches_in_process() {
    let catalog = pmtg_envs::catalog();
    let mut remote = GrpcTarget::start();
    let mut local = LocalTarget { catalog: catalog.clone() };
    // Plus the Minitaur with its optional observation element (a longer spec).
    let mut cases = contract::standard_cases(&catalog);
    let sped = [
        ("speed_observation_tau".to_owned(), pmtg_core::config::Value::Number(0.3)),
        ("episode_seconds".to_owned(), pmtg_core::config::Value::Number(2.0)),
    ];
    cases.push(("minitaur".to_owned(), pmtg_core::config::Overrides::from(sped)));
    for (id, o) in cases {
        let opts = ContractOptions::default();
        let r = contract::check(&mut remote, &id, &o, &opts).unwrap_or_else(|e| panic!("{id} {o:?} over gRPC: {e}"));
        let l = contract::check(&mut local, &id, &o, &opts).unwrap_or_else(|e| panic!("{id} {o:?} in-process: {e}"));
        assert_eq!(r, l, "{id} {o:?}: remote and in-process episodes differ");
        assert_eq!(r.episode_return.to_bits(), l.episode_return.to_bits());
    }
}
