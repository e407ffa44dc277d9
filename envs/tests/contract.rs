//! Every shipped environment, under each of its controllers, passes the
//! generic contract (`pmtg_core::contract`) in-process.

use pmtg_core::contract::{ContractOptions, LocalTarget, check, standard_cases};

#[test]
fn every_env_passes_the_contract_in_process() {
    let catalog = pmtg_envs::catalog();
    let cases = standard_cases(&catalog);
    assert!(cases.len() >= 3);
    let mut t = LocalTarget { catalog };
    for (id, o) in cases {
        let r = check(&mut t, &id, &o, &ContractOptions::default()).unwrap_or_else(|e| panic!("{id} {o:?}: {e}"));
        assert!(r.episode_steps > 0);
    }
}
