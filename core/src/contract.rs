//! The contract every environment must pass (after dm_env_rpc's compliance
//! suite): spec shapes and bounds, reset/step semantics, the three autoreset
//! modes, seeding, atomic failure of bad calls, and bit-identical determinism.
//!
//! It is written against [`Target`], so the same checks run on in-process
//! sessions ([`LocalTarget`]) and through the gRPC server (the tests crate
//! implements `Target` for the Rust client).

use std::fmt::Debug;

use crate::config::{ConfigKey, KeyKind, Overrides, Value};
use crate::env::Catalog;
use crate::error::EnvError;
use crate::rng::Rng;
use crate::session::{AutoresetMode, ResetOutput, SeedSpec, Session, StepOutput};
use crate::spec::EnvSpec;

/// Something sessions can be created on and driven through.
pub trait Target {
    /// A created session.
    type Handle;
    /// The error a failed call gives.
    type Error: Debug;
    /// Creates a session with explicit per-copy seeds.
    fn create(
        &mut self,
        env_id: &str,
        overrides: &Overrides,
        seeds: &[u64],
        mode: AutoresetMode,
    ) -> Result<(Self::Handle, EnvSpec), Self::Error>;
    /// Resets, with per-copy episode configs (empty: keep every copy's).
    fn reset(
        &mut self,
        h: &mut Self::Handle,
        seeds: &SeedSpec,
        mask: Option<&[bool]>,
        configs: &[Overrides],
    ) -> Result<ResetOutput, Self::Error>;
    /// Steps.
    fn step(&mut self, h: &mut Self::Handle, actions: &[f32]) -> Result<StepOutput, Self::Error>;
    /// The config keys of `env_id` as the target describes them.
    fn config_keys(&mut self, env_id: &str) -> Result<Vec<KeyInfo>, Self::Error>;
    /// Frames of every copy, RGB8 `width` x `height` each (the Render rpc).
    fn render(&mut self, h: &mut Self::Handle, width: u32, height: u32) -> Result<Vec<Vec<u8>>, Self::Error>;
}

/// One config key as a target describes it (what the contract needs to
/// probe per-episode configs).
#[derive(Debug, Clone, PartialEq)]
pub struct KeyInfo {
    /// The key.
    pub name: String,
    /// Its default.
    pub default: Value,
    /// Its bounds (number and integer keys).
    pub range: Option<(f64, f64)>,
    /// It may change between episodes.
    pub per_episode: bool,
}

impl KeyInfo {
    /// A schema key's description.
    pub fn of(k: &ConfigKey) -> Self {
        let range = match k.kind {
            KeyKind::Number { min, max, .. } => Some((min, max)),
            KeyKind::Integer { min, max, .. } => Some((min as f64, max as f64)),
            _ => None,
        };
        Self { name: k.name.to_owned(), default: k.default_value(), range, per_episode: k.per_episode }
    }

    /// A value other than the default and within bounds (half-way to the
    /// lower bound for numbers), or `None` for keys the contract does not
    /// probe (choices).
    fn probe(&self) -> Option<Value> {
        match (&self.default, self.range) {
            (Value::Number(d), Some((lo, _))) if lo < *d => Some(Value::Number(0.5 * (d + lo))),
            (Value::Number(d), Some((_, hi))) if hi > *d => Some(Value::Number(0.5 * (d + hi))),
            (Value::Integer(d), Some((lo, _))) if (lo as i64) < *d => Some(Value::Integer((d + lo as i64) / 2)),
            (Value::Flag(b), _) => Some(Value::Flag(!b)),
            _ => None,
        }
    }
}

/// In-process sessions from a catalog.
#[derive(Debug)]
pub struct LocalTarget {
    /// The environments.
    pub catalog: Catalog,
}

impl Target for LocalTarget {
    type Handle = Session;
    type Error = EnvError;
    fn create(
        &mut self,
        env_id: &str,
        overrides: &Overrides,
        seeds: &[u64],
        mode: AutoresetMode,
    ) -> Result<(Session, EnvSpec), EnvError> {
        let s = Session::new("contract", self.catalog.get(env_id)?.as_ref(), overrides, seeds.to_vec(), mode)?;
        let spec = s.spec().clone();
        Ok((s, spec))
    }
    fn reset(
        &mut self,
        h: &mut Session,
        seeds: &SeedSpec,
        mask: Option<&[bool]>,
        configs: &[Overrides],
    ) -> Result<ResetOutput, EnvError> {
        h.reset_with_configs(seeds, mask, configs)
    }
    fn step(&mut self, h: &mut Session, actions: &[f32]) -> Result<StepOutput, EnvError> {
        h.step(actions)
    }
    fn config_keys(&mut self, env_id: &str) -> Result<Vec<KeyInfo>, EnvError> {
        Ok(self.catalog.get(env_id)?.schema().keys.iter().map(KeyInfo::of).collect())
    }
    fn render(&mut self, h: &mut Session, width: u32, height: u32) -> Result<Vec<Vec<u8>>, EnvError> {
        Ok(h.render(&[], width, height)?.into_iter().map(|f| f.rgb).collect())
    }
}

/// Knobs of a contract run.
#[derive(Debug, Clone)]
pub struct ContractOptions {
    /// Seed of the sessions and of the random actions.
    pub seed: u64,
    /// An episode must end (terminate or truncate) within this many steps.
    pub max_rollout_steps: usize,
}

impl Default for ContractOptions {
    fn default() -> Self {
        Self { seed: 7, max_rollout_steps: 20_000 }
    }
}

/// What a passing run saw.
#[derive(Debug, Clone, PartialEq)]
pub struct ContractReport {
    /// Steps of the reference episode.
    pub episode_steps: usize,
    /// Whether it ended by termination (else truncation).
    pub terminated: bool,
    /// Its undiscounted return.
    pub episode_return: f64,
}

macro_rules! ensure {
    ($cond:expr, $($msg:tt)+) => {
        {
            let holds: bool = $cond;
            if !holds {
                return Err(format!($($msg)+));
            }
        }
    };
}

fn ok<T, E: Debug>(r: Result<T, E>, what: &str) -> Result<T, String> {
    r.map_err(|e| format!("{what} failed: {e:?}"))
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn check_spec(spec: &EnvSpec) -> Result<(), String> {
    for t in [&spec.observation, &spec.action] {
        ensure!(t.dim() > 0, "{}: empty", t.name);
        ensure!(
            t.high.len() == t.dim() && t.element_names.len() == t.dim(),
            "{}: low/high/names lengths differ",
            t.name
        );
        for i in 0..t.dim() {
            ensure!(t.low[i].is_finite() && t.high[i].is_finite(), "{}[{i}]: bounds not finite", t.name);
            ensure!(t.low[i] <= t.high[i], "{}[{i}]: low > high", t.name);
            ensure!(!t.element_names[i].is_empty(), "{}[{i}]: no name", t.name);
        }
    }
    let mut keys = spec.info_keys.clone();
    keys.sort();
    keys.dedup();
    ensure!(keys.len() == spec.info_keys.len(), "info keys are not unique: {:?}", spec.info_keys);
    ensure!(spec.max_episode_steps > 0, "max_episode_steps is 0");
    ensure!(spec.control_dt > 0.0, "control_dt is not positive");
    Ok(())
}

/// A random action within bounds.
fn random_action(spec: &EnvSpec, rng: &mut Rng) -> Vec<f32> {
    let a = &spec.action;
    (0..a.dim()).map(|i| rng.range(f64::from(a.low[i]), f64::from(a.high[i])) as f32).collect()
}

/// One reference episode of a single copy (autoreset DISABLED).
struct Episode {
    first_obs: Vec<f32>,
    actions: Vec<Vec<f32>>,
    steps: Vec<StepOutput>,
    /// The observation of an unseeded reset right after the episode.
    next_reset_obs: Vec<f32>,
}

fn reference_episode<T: Target>(
    t: &mut T,
    env_id: &str,
    o: &Overrides,
    opts: &ContractOptions,
    seed: u64,
) -> Result<(EnvSpec, Episode), String> {
    let (mut h, spec) = ok(t.create(env_id, o, &[seed], AutoresetMode::Disabled), "create")?;
    ensure!(t.step(&mut h, &random_action(&spec, &mut Rng::new(0))).is_err(), "step before reset was accepted");
    let first = ok(t.reset(&mut h, &SeedSpec::Base(seed), None, &[]), "reset")?;
    ensure!(
        first.observations.len() == spec.observation.dim() && first.infos.len() == spec.info_keys.len(),
        "reset returned the wrong shapes"
    );
    ensure!(
        spec.observation.contains(&first.observations),
        "reset observation outside the spec: {:?}",
        first.observations
    );
    ensure!(first.infos.iter().all(|v| v.is_finite()), "reset info not finite");
    let mut arng = Rng::new(opts.seed ^ 0xA5A5);
    let mut ep = Episode { first_obs: first.observations, actions: vec![], steps: vec![], next_reset_obs: vec![] };
    loop {
        let a = random_action(&spec, &mut arng);
        let s = ok(t.step(&mut h, &a), "step")?;
        let k = ep.steps.len() + 1;
        ensure!(
            spec.observation.contains(&s.observations),
            "step {k}: observation outside the spec: {:?}",
            s.observations
        );
        ensure!(s.rewards.len() == 1 && s.rewards[0].is_finite(), "step {k}: bad reward {:?}", s.rewards);
        ensure!(s.infos.len() == spec.info_keys.len() && s.infos.iter().all(|v| v.is_finite()), "step {k}: bad info");
        ensure!(s.final_observations.is_none(), "step {k}: final observations outside SAME_STEP");
        let (term, trunc) = (s.terminated[0] != 0, s.truncated[0] != 0);
        ensure!(!trunc || term || k == spec.max_episode_steps as usize, "step {k}: truncated before max_episode_steps");
        ensure!(
            k < spec.max_episode_steps as usize || term || trunc,
            "step {k}: not truncated at max_episode_steps = {}",
            spec.max_episode_steps
        );
        ep.actions.push(a);
        ep.steps.push(s);
        if term || trunc {
            break;
        }
        ensure!(k < opts.max_rollout_steps, "episode did not end within {} steps", opts.max_rollout_steps);
    }
    let a = ep.actions[0].clone();
    ensure!(t.step(&mut h, &a).is_err(), "DISABLED: stepping an ended episode was accepted");
    let r = ok(t.reset(&mut h, &SeedSpec::Continue, Some(&[true]), &[]), "masked reset")?;
    ep.next_reset_obs = r.observations;
    Ok((spec, ep))
}

/// Runs the whole contract for `env_id` under `overrides`.
pub fn check<T: Target>(
    t: &mut T,
    env_id: &str,
    overrides: &Overrides,
    opts: &ContractOptions,
) -> Result<ContractReport, String> {
    let seed = opts.seed;
    let (spec, ep) = reference_episode(t, env_id, overrides, opts, seed)?;
    check_spec(&spec)?;
    let n_steps = ep.steps.len();
    let last = ep.steps.last().expect("at least one step");
    let report = ContractReport {
        episode_steps: n_steps,
        terminated: last.terminated[0] != 0,
        episode_return: ep.steps.iter().map(|s| f64::from(s.rewards[0])).sum(),
    };

    // Determinism: a second session with the same seed and actions is bit-identical.
    let (_, ep2) = reference_episode(t, env_id, overrides, opts, seed)?;
    ensure!(bits(&ep.first_obs) == bits(&ep2.first_obs), "same seed, different first observation");
    ensure!(ep.steps.len() == ep2.steps.len(), "same seed and actions, different episode length");
    for (k, (a, b)) in ep.steps.iter().zip(&ep2.steps).enumerate() {
        ensure!(
            bits(&a.observations) == bits(&b.observations)
                && bits(&a.rewards) == bits(&b.rewards)
                && bits(&a.infos) == bits(&b.infos)
                && a.terminated == b.terminated
                && a.truncated == b.truncated,
            "step {}: same seed and actions, different result",
            k + 1
        );
    }
    ensure!(bits(&ep.next_reset_obs) == bits(&ep2.next_reset_obs), "unseeded reset does not continue the stream");

    // Bad actions fail and leave the state unchanged.
    let (mut h, _) = ok(t.create(env_id, overrides, &[seed], AutoresetMode::Disabled), "create")?;
    ok(t.reset(&mut h, &SeedSpec::Base(seed), None, &[]), "reset")?;
    let ad = spec.action.dim();
    let mut bad = vec![ep.actions[0].clone(); 4];
    bad[0][0] = f32::NAN;
    bad[1][ad - 1] = f32::INFINITY;
    bad[2][0] = spec.action.high[0] + 1.0;
    bad[3].push(0.0);
    for b in &bad {
        ensure!(t.step(&mut h, b).is_err(), "bad action {b:?} was accepted");
    }
    ensure!(t.step(&mut h, &ep.actions[0][..ad - 1]).is_err(), "short action was accepted");
    let s = ok(t.step(&mut h, &ep.actions[0]), "step after rejected steps")?;
    ensure!(bits(&s.observations) == bits(&ep.steps[0].observations), "a rejected step changed the state");

    // Batches: copy i is seeded seed + i; copy 0 replays the reference.
    let (_, ep_b) = reference_episode(t, env_id, overrides, opts, seed.wrapping_add(1))?;
    for mode in [AutoresetMode::NextStep, AutoresetMode::SameStep] {
        let seeds = [seed, seed.wrapping_add(1)];
        let (mut h, _) = ok(t.create(env_id, overrides, &seeds, mode), "create batch")?;
        let r = ok(t.reset(&mut h, &SeedSpec::Base(seed), None, &[]), "reset batch")?;
        let od = spec.observation.dim();
        ensure!(bits(&r.observations[..od]) == bits(&ep.first_obs), "{mode:?}: batch copy 0 differs from seed");
        ensure!(bits(&r.observations[od..]) == bits(&ep_b.first_obs), "{mode:?}: batch copy 1 is not seed + 1");
        for k in 0..n_steps {
            // Copy 1 replays copy 0's actions only while they fit its episode; afterwards any valid action.
            let mut acts = ep.actions[k].clone();
            acts.extend_from_slice(&ep.actions[k]);
            let s = ok(t.step(&mut h, &acts), "batch step")?;
            let want = &ep.steps[k];
            ensure!(bits(&s.rewards[..1]) == bits(&want.rewards), "{mode:?} step {}: reward differs", k + 1);
            ensure!(
                s.terminated[0] == want.terminated[0] && s.truncated[0] == want.truncated[0],
                "{mode:?}: flags differ"
            );
            let ended = k + 1 == n_steps;
            match mode {
                AutoresetMode::SameStep if ended => {
                    let fo = s.final_observations.as_ref().ok_or("SAME_STEP: no final observations")?;
                    ensure!(bits(&fo[..od]) == bits(&want.observations), "SAME_STEP: final observation differs");
                    let fi = s.final_infos.as_ref().ok_or("SAME_STEP: no final infos")?;
                    ensure!(bits(&fi[..want.infos.len()]) == bits(&want.infos), "SAME_STEP: final info differs");
                    ensure!(bits(&s.observations[..od]) == bits(&ep.next_reset_obs), "SAME_STEP: not reset in place");
                }
                _ => ensure!(
                    bits(&s.observations[..od]) == bits(&want.observations),
                    "{mode:?} step {}: obs differs",
                    k + 1
                ),
            }
        }
        if mode == AutoresetMode::NextStep {
            // The step after the end is the reset: action ignored, reward 0, flags clear.
            let mut acts = ep.actions[0].clone();
            acts.extend_from_slice(&ep.actions[0]);
            let s = ok(t.step(&mut h, &acts), "NEXT_STEP reset step")?;
            ensure!(bits(&s.observations[..od]) == bits(&ep.next_reset_obs), "NEXT_STEP: reset observation differs");
            ensure!(
                s.rewards[0] == 0.0 && s.terminated[0] == 0 && s.truncated[0] == 0,
                "NEXT_STEP: reset step not neutral"
            );
        }
    }
    check_episode_configs(t, env_id, overrides, opts, &ep)?;
    check_render(t, env_id, overrides, seed, &ep)?;
    Ok(report)
}

/// Frames (the Render rpc): refused before the first reset and outside the
/// size bounds; of the asked size and not of one colour; the same seed and
/// actions give the same frames; they change as the episode goes on; and
/// rendering between steps changes nothing.
fn check_render<T: Target>(
    t: &mut T,
    env_id: &str,
    overrides: &Overrides,
    seed: u64,
    ep: &Episode,
) -> Result<(), String> {
    let (w, h) = (48u32, 32u32);
    let mut frames_of_run = || -> Result<Vec<Vec<u8>>, String> {
        let (mut s, _) = ok(t.create(env_id, overrides, &[seed], AutoresetMode::Disabled), "create")?;
        ensure!(t.render(&mut s, w, h).is_err(), "a frame before the first reset was drawn");
        ok(t.reset(&mut s, &SeedSpec::Base(seed), None, &[]), "reset")?;
        for (bad_w, bad_h) in [(w, 8), (4000, h), (0, 0)] {
            ensure!(t.render(&mut s, bad_w, bad_h).is_err(), "a {bad_w} x {bad_h} frame was drawn");
        }
        let mut frames = vec![ok(t.render(&mut s, w, h), "render after reset")?.remove(0)];
        let m = ep.steps.len().min(25);
        for (k, a) in ep.actions.iter().take(m).enumerate() {
            let out = ok(t.step(&mut s, a), "step between frames")?;
            ensure!(
                bits(&out.observations) == bits(&ep.steps[k].observations)
                    && bits(&out.infos) == bits(&ep.steps[k].infos),
                "step {}: rendering between steps changed the episode",
                k + 1
            );
            let f = ok(t.render(&mut s, w, h), "render")?;
            ensure!(f.len() == 1 && f[0].len() == (w * h * 3) as usize, "a frame of the wrong size");
            frames.push(f.into_iter().next().unwrap_or_default());
        }
        Ok(frames)
    };
    let a = frames_of_run()?;
    let b = frames_of_run()?;
    ensure!(a == b, "the same seed and actions gave different frames");
    let first = &a[0];
    let distinct: std::collections::BTreeSet<&[u8]> = first.chunks(3).collect();
    ensure!(distinct.len() > 3, "the first frame has {} colours: blank", distinct.len());
    if a.len() > 10 {
        ensure!(a.iter().any(|f| f != first), "{} frames did not change as the episode went on", a.len());
    }
    Ok(())
}

/// Per-episode configs: a per-episode key set at reset runs bit for bit as a
/// session created with it; the setting stays for the resets after it and an
/// empty entry restores the session's config; a fixed key, an unknown key, a
/// value out of bounds or a wrong number of entries is refused, naming the
/// key or field, without changing the running episode.
fn check_episode_configs<T: Target>(
    t: &mut T,
    env_id: &str,
    overrides: &Overrides,
    opts: &ContractOptions,
    ep: &Episode,
) -> Result<(), String> {
    let keys = ok(t.config_keys(env_id), "config keys")?;
    let seed = SeedSpec::Base(opts.seed);
    let actions = &ep.actions[..ep.actions.len().min(20)];
    // The first observation and info, then every step's, of one run.
    let run = |t: &mut T, h: &mut T::Handle, first: ResetOutput| -> Result<Vec<Vec<u32>>, String> {
        let mut out = vec![bits(&first.observations), bits(&first.infos)];
        for a in actions {
            let s = ok(t.step(h, a), "step")?;
            out.extend([bits(&s.observations), bits(&s.rewards), bits(&s.infos)]);
            if s.terminated[0] != 0 || s.truncated[0] != 0 {
                break;
            }
        }
        Ok(out)
    };
    let (mut h, _) = ok(t.create(env_id, overrides, &[opts.seed], AutoresetMode::Disabled), "create")?;
    let first = ok(t.reset(&mut h, &seed, None, &[]), "reset")?;
    let base = run(t, &mut h, first)?;
    let mut changed = 0;
    for key in keys.iter().filter(|k| k.per_episode && !overrides.contains_key(&k.name)) {
        let Some(value) = key.probe() else { continue };
        let one = Overrides::from([(key.name.clone(), value.clone())]);
        let mut created = overrides.clone();
        created.insert(key.name.clone(), value.clone());
        let per_episode = t.reset(&mut h, &seed, None, std::slice::from_ref(&one));
        let want = match t.create(env_id, &created, &[opts.seed], AutoresetMode::Disabled) {
            Ok((mut c, _)) => {
                let first = ok(t.reset(&mut c, &seed, None, &[]), "reset")?;
                run(t, &mut c, first)?
            }
            Err(e) => {
                ensure!(per_episode.is_err(), "{} = {value:?}: refused at creation ({e:?}), taken at reset", key.name);
                continue;
            }
        };
        let got = run(t, &mut h, ok(per_episode, &format!("reset with {} = {value:?}", key.name))?)?;
        ensure!(got == want, "{} = {value:?} at reset differs from a session created with it", key.name);
        let again = ok(t.reset(&mut h, &seed, None, &[]), "reset keeping the episode config")?;
        ensure!(run(t, &mut h, again)? == want, "{}: a reset without configs dropped the episode config", key.name);
        let restored = ok(t.reset(&mut h, &seed, None, &[Overrides::new()]), "reset with an empty config")?;
        ensure!(
            run(t, &mut h, restored)? == base,
            "{}: an empty episode config did not restore the session's",
            key.name
        );
        changed += usize::from(want != base);
    }
    let probed = keys.iter().filter(|k| k.per_episode && k.probe().is_some()).count();
    ensure!(probed == 0 || changed > 0, "no per-episode key changed the first {} steps", actions.len());

    // Refusals, in the middle of an episode: it goes on as if they never came.
    let first = ok(t.reset(&mut h, &seed, None, &[]), "reset")?;
    ensure!(bits(&first.observations) == base[0], "reset after the probes is not the session's");
    ok(t.step(&mut h, &actions[0]), "step")?;
    let mut bad: Vec<(String, Vec<Overrides>)> = Vec::new();
    if let Some(fixed) = keys.iter().find(|k| !k.per_episode) {
        let v = fixed.probe().unwrap_or_else(|| fixed.default.clone());
        bad.push((fixed.name.clone(), vec![Overrides::from([(fixed.name.clone(), v)])]));
    }
    if let Some(k) = keys.iter().find(|k| k.per_episode && matches!(k.default, Value::Number(_)) && k.range.is_some()) {
        let above = k.range.expect("checked").1 + 1.0;
        bad.push((k.name.clone(), vec![Overrides::from([(k.name.clone(), Value::Number(above))])]));
    }
    bad.push(("no_such_key".into(), vec![Overrides::from([("no_such_key".to_owned(), Value::Flag(true))])]));
    bad.push(("episode_configs".into(), vec![Overrides::new(), Overrides::new()]));
    for (name, configs) in &bad {
        match t.reset(&mut h, &seed, None, configs) {
            Ok(_) => return Err(format!("episode config {configs:?} was accepted")),
            Err(e) => {
                ensure!(format!("{e:?}").contains(name.as_str()), "refusal of {configs:?} does not name {name}: {e:?}")
            }
        }
    }
    if let Some(a) = actions.get(1) {
        let s = ok(t.step(&mut h, a), "step after refused resets")?;
        ensure!(bits(&s.observations) == base[5], "a refused reset changed the running episode");
    }
    Ok(())
}

/// Every `(env_id, overrides)` the contract should cover: each env of the
/// catalog under each value of its `controller` key (or its defaults).
pub fn standard_cases(catalog: &Catalog) -> Vec<(String, Overrides)> {
    use crate::config::{KeyKind, Value};
    let mut cases = Vec::new();
    for kind in catalog.kinds() {
        let controller = kind.schema().keys.iter().find(|k| k.name == "controller");
        match controller.map(|k| &k.kind) {
            Some(KeyKind::Choice { choices, .. }) => {
                for c in *choices {
                    let o = Overrides::from([("controller".to_owned(), Value::Text((*c).to_owned()))]);
                    cases.push((kind.id().to_owned(), o));
                }
            }
            _ => cases.push((kind.id().to_owned(), Overrides::new())),
        }
    }
    cases
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The contract must be able to fail: an env that ignores its seed is caught.
    #[test]
    fn the_contract_catches_a_broken_env() {
        use crate::config::{Config, ConfigSchema};
        use crate::env::{Env, EnvKind, Transition};
        #[derive(Debug)]
        struct Leaky(EnvSpec, u32);
        impl Env for Leaky {
            fn spec(&self) -> &EnvSpec {
                &self.0
            }
            fn reset(&mut self, _: &mut Rng, obs: &mut [f32], _: &mut [f32]) {
                obs[0] = 0.0;
                self.1 = 0;
            }
            fn step(&mut self, _: &[f32], _: &mut Rng, obs: &mut [f32], _: &mut [f32]) -> Transition {
                self.1 += 1;
                obs[0] = 2.0; // outside the declared bounds
                Transition { reward: 0.0, terminated: false, truncated: self.1 >= 5 }
            }
            fn set_episode_config(&mut self, _: &Config) -> Result<(), EnvError> {
                Ok(())
            }
        }
        #[derive(Debug)]
        struct LeakyKind(ConfigSchema);
        impl EnvKind for LeakyKind {
            fn id(&self) -> &'static str {
                "leaky"
            }
            fn description(&self) -> &'static str {
                "broken"
            }
            fn schema(&self) -> &ConfigSchema {
                &self.0
            }
            fn make(&self, _: &Config) -> Result<Box<dyn Env>, EnvError> {
                let t = crate::spec::TensorSpec::from_elements("o", &[("v", -1.0, 1.0)]);
                Ok(Box::new(Leaky(
                    EnvSpec {
                        observation: t.clone(),
                        action: t,
                        info_keys: vec![],
                        max_episode_steps: 5,
                        control_dt: 1.0,
                    },
                    0,
                )))
            }
        }
        let catalog = Catalog::new(vec![std::sync::Arc::new(LeakyKind(ConfigSchema { env: "leaky", keys: vec![] }))]);
        let err =
            check(&mut LocalTarget { catalog }, "leaky", &Overrides::new(), &ContractOptions::default()).unwrap_err();
        assert!(err.contains("observation outside the spec"), "{err}");
    }
}
