//! Batched sessions: `num_envs` independent copies of one environment,
//! reset and stepped together, with per-copy seeded random streams and
//! Gymnasium 1.x autoreset semantics.
//!
//! Every call validates all of its input before it touches any state, so a
//! failed call leaves the session exactly as it was.

use crate::config::{Config, ConfigSchema, Overrides};
use crate::env::{Env, EnvKind};
use crate::error::EnvError;
use crate::rng::Rng;
use crate::spec::EnvSpec;

/// What a batch does when a copy's episode ends (Gymnasium's `AutoresetMode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AutoresetMode {
    /// The next step resets the copy, ignoring its action (Gymnasium's default).
    #[default]
    NextStep,
    /// The copy is reset within the step that ended it; the ended episode's
    /// last observation and info are returned separately.
    SameStep,
    /// No autoreset: an ended copy must be reset explicitly.
    Disabled,
}

/// How a reset seeds the copies' random streams.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum SeedSpec {
    /// Keep each copy's stream going.
    #[default]
    Continue,
    /// Copy `i` restarts from `seed + i` (wrapping).
    Base(u64),
    /// Copy `i` restarts from `seeds[i]`.
    Each(Vec<u64>),
}

impl SeedSpec {
    /// The per-copy seeds, if any, checked against the batch size.
    pub fn per_env(&self, field: &str, num_envs: usize) -> Result<Option<Vec<u64>>, EnvError> {
        match self {
            SeedSpec::Continue => Ok(None),
            SeedSpec::Base(s) => Ok(Some((0..num_envs as u64).map(|i| s.wrapping_add(i)).collect())),
            SeedSpec::Each(v) if v.len() == num_envs => Ok(Some(v.clone())),
            SeedSpec::Each(v) => Err(EnvError::InvalidArgument {
                field: field.to_owned(),
                reason: format!("got {} seeds, expected one per env (num_envs = {num_envs})", v.len()),
            }),
        }
    }
}

/// Observations and infos of a reset, row-major `[num_envs, dim]`.
#[derive(Debug, Clone, PartialEq)]
pub struct ResetOutput {
    /// `[num_envs, obs_dim]`.
    pub observations: Vec<f32>,
    /// `[num_envs, info_dim]`.
    pub infos: Vec<f32>,
}

/// The result of one batched step.
#[derive(Debug, Clone, PartialEq)]
pub struct StepOutput {
    /// `[num_envs, obs_dim]`.
    pub observations: Vec<f32>,
    /// `[num_envs]`.
    pub rewards: Vec<f32>,
    /// `[num_envs]`, 0 or 1.
    pub terminated: Vec<u8>,
    /// `[num_envs]`, 0 or 1.
    pub truncated: Vec<u8>,
    /// `[num_envs, info_dim]`.
    pub infos: Vec<f32>,
    /// SAME_STEP only: `[num_envs, obs_dim]`, the ended episodes' last observations (0 elsewhere).
    pub final_observations: Option<Vec<f32>>,
    /// SAME_STEP only: `[num_envs, info_dim]`, the ended episodes' last infos (0 elsewhere).
    pub final_infos: Option<Vec<f32>>,
}

/// A copy whose step is estimated above this runs in parallel with the
/// other copies of its batch.
const PARALLEL_STEP_COST: std::time::Duration = std::time::Duration::from_micros(50);

/// One copy's share of a batched step: its index, slot, observation and info rows.
type SlotRow<'a> = (usize, ((&'a mut Slot, &'a mut [f32]), &'a mut [f32]));

#[derive(Debug, Default)]
struct SlotStep {
    reward: f32,
    terminated: bool,
    truncated: bool,
    /// SAME_STEP: the ended episode's last observation and info.
    last: Option<(Vec<f32>, Vec<f32>)>,
}

#[derive(Debug)]
struct Slot {
    env: Box<dyn Env>,
    rng: Rng,
    /// The episode ended and the copy awaits its (auto)reset.
    ended: bool,
    /// The copy's episode overrides and the config they resolve to (`None`:
    /// the session's config).
    episode: Option<(Overrides, Config)>,
}

/// A batch of env copies.
#[derive(Debug)]
pub struct Session {
    id: String,
    env_id: String,
    spec: EnvSpec,
    config: Config,
    schema: ConfigSchema,
    mode: AutoresetMode,
    seeds: Vec<u64>,
    step_cost: std::time::Duration,
    slots: Vec<Slot>,
    started: bool,
    obs: Vec<f32>,
    info: Vec<f32>,
}

impl Session {
    /// Creates `seeds.len()` copies of `kind` under `overrides`; copy `i`'s
    /// stream starts from `seeds[i]`. `id` names the session in errors.
    pub fn new(
        id: impl Into<String>,
        kind: &dyn EnvKind,
        overrides: &Overrides,
        seeds: Vec<u64>,
        mode: AutoresetMode,
    ) -> Result<Self, EnvError> {
        if seeds.is_empty() {
            return Err(EnvError::InvalidArgument { field: "num_envs".into(), reason: "must be at least 1".into() });
        }
        let config = kind.schema().resolve(overrides)?;
        let slots = seeds
            .iter()
            .map(|&s| Ok(Slot { env: kind.make(&config)?, rng: Rng::new(s), ended: false, episode: None }))
            .collect::<Result<Vec<_>, EnvError>>()?;
        let spec = slots[0].env.spec().clone();
        let n = slots.len();
        Ok(Self {
            id: id.into(),
            env_id: kind.id().to_owned(),
            obs: vec![0.0; n * spec.observation.dim()],
            info: vec![0.0; n * spec.info_keys.len()],
            spec,
            config,
            schema: kind.schema().clone(),
            mode,
            step_cost: kind.step_cost_hint() * n as u32,
            seeds,
            slots,
            started: false,
        })
    }

    /// The session id.
    pub fn id(&self) -> &str {
        &self.id
    }
    /// The env id.
    pub fn env_id(&self) -> &str {
        &self.env_id
    }
    /// Specs of one copy.
    pub fn spec(&self) -> &EnvSpec {
        &self.spec
    }
    /// The resolved config.
    pub fn config(&self) -> &Config {
        &self.config
    }
    /// Number of copies.
    pub fn num_envs(&self) -> usize {
        self.slots.len()
    }
    /// The autoreset mode.
    pub fn autoreset_mode(&self) -> AutoresetMode {
        self.mode
    }
    /// The seeds the copies started from.
    pub fn initial_seeds(&self) -> &[u64] {
        &self.seeds
    }
    /// Rough wall time of one batched step (the kind's hint x num_envs).
    pub fn step_cost_hint(&self) -> std::time::Duration {
        self.step_cost
    }

    /// The current observations and infos of every copy (what the last reset
    /// or step returned).
    pub fn current(&self) -> ResetOutput {
        ResetOutput { observations: self.obs.clone(), infos: self.info.clone() }
    }

    /// The episode overrides copy `env` runs under (empty: the session's config).
    pub fn episode_overrides(&self, env: usize) -> Overrides {
        self.slots[env].episode.as_ref().map(|(o, _)| o.clone()).unwrap_or_default()
    }

    /// Resets the copies selected by `mask` (all when `None`), reseeding them
    /// as `seeds` says, and returns every copy's current observation and info.
    pub fn reset(&mut self, seeds: &SeedSpec, mask: Option<&[bool]>) -> Result<ResetOutput, EnvError> {
        self.reset_with_configs(seeds, mask, &[])
    }

    /// [`Session::reset`] with per-copy episode configs: empty keeps every
    /// copy's; otherwise one entry per copy, and entry `i` (overrides of
    /// per-episode keys only, checked like creation-time keys) replaces copy
    /// `i`'s episode overrides if the copy is reset, for this episode and the
    /// ones after it (autoresets included): keys an entry does not name go
    /// back to the session's values. Entries of copies not reset are checked
    /// and not applied.
    pub fn reset_with_configs(
        &mut self,
        seeds: &SeedSpec,
        mask: Option<&[bool]>,
        configs: &[Overrides],
    ) -> Result<ResetOutput, EnvError> {
        let n = self.num_envs();
        if !configs.is_empty() && configs.len() != n {
            return Err(EnvError::InvalidArgument {
                field: "episode_configs".into(),
                reason: format!("has {} entries, expected none or one per env (num_envs = {n})", configs.len()),
            });
        }
        let resolved = configs
            .iter()
            .enumerate()
            .map(|(index, o)| {
                self.schema
                    .resolve_episode(&self.config, o)
                    .map_err(|e| EnvError::EpisodeConfig { index, source: Box::new(e) })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let seeds = seeds.per_env("seeds", n)?;
        if let Some(m) = mask {
            if m.len() != n {
                return Err(EnvError::InvalidArgument {
                    field: "reset_mask".into(),
                    reason: format!("has {} entries, expected one per env (num_envs = {n})", m.len()),
                });
            }
            if !self.started && !m.iter().all(|&b| b) {
                return Err(EnvError::InvalidArgument {
                    field: "reset_mask".into(),
                    reason: "the first reset of a session must reset every env".into(),
                });
            }
        }
        let selected = |i: usize| mask.is_none_or(|m| m[i]);
        // Hand the new configs to the copies; a copy that refuses one (a
        // cross-key check) puts the copies before it back as they were.
        for i in (0..resolved.len()).filter(|&i| selected(i)) {
            if let Err(e) = self.slots[i].env.set_episode_config(&resolved[i]) {
                for j in (0..i).filter(|&j| selected(j)) {
                    let slot = &mut self.slots[j];
                    let previous = slot.episode.as_ref().map_or(&self.config, |(_, c)| c);
                    slot.env.set_episode_config(previous).expect("a config the copy took before");
                }
                return Err(EnvError::EpisodeConfig { index: i, source: Box::new(e) });
            }
        }
        for (i, config) in resolved.into_iter().enumerate().filter(|(i, _)| selected(*i)) {
            self.slots[i].episode = (!configs[i].is_empty()).then(|| (configs[i].clone(), config));
        }
        let (od, id) = (self.spec.observation.dim(), self.spec.info_keys.len());
        for (i, slot) in self.slots.iter_mut().enumerate() {
            if !selected(i) {
                continue;
            }
            if let Some(s) = &seeds {
                slot.rng = Rng::new(s[i]);
            }
            slot.env.reset(&mut slot.rng, &mut self.obs[i * od..(i + 1) * od], &mut self.info[i * id..(i + 1) * id]);
            slot.ended = false;
        }
        self.started = true;
        Ok(ResetOutput { observations: self.obs.clone(), infos: self.info.clone() })
    }

    /// Checks a step's actions against the session without changing anything.
    pub fn validate_actions(&self, actions: &[f32]) -> Result<(), EnvError> {
        if !self.started {
            return Err(EnvError::NotReset { session: self.id.clone(), call: "step" });
        }
        let spec = &self.spec.action;
        let ad = spec.dim();
        if actions.len() != self.num_envs() * ad {
            return Err(self.action_shape_error(actions.len() * 4));
        }
        for (env, row) in actions.chunks_exact(ad).enumerate() {
            for (index, &value) in row.iter().enumerate() {
                let name = || spec.element_names[index].clone();
                if !value.is_finite() {
                    return Err(EnvError::NonFiniteAction { env, index, name: name(), value });
                }
                let (low, high) = (spec.low[index], spec.high[index]);
                if value < low || value > high {
                    return Err(EnvError::ActionOutOfBounds { env, index, name: name(), value, low, high });
                }
            }
        }
        if self.mode == AutoresetMode::Disabled
            && let Some(env) = self.slots.iter().position(|s| s.ended)
        {
            return Err(EnvError::EpisodeEnded { session: self.id.clone(), env });
        }
        Ok(())
    }

    /// Steps every copy with its row of `actions` (`[num_envs, action_dim]`).
    pub fn step(&mut self, actions: &[f32]) -> Result<StepOutput, EnvError> {
        self.validate_actions(actions)?;
        let n = self.num_envs();
        let (od, id, ad) = (self.spec.observation.dim(), self.spec.info_keys.len(), self.spec.action.dim());
        let same_step = self.mode == AutoresetMode::SameStep;
        let mut out = StepOutput {
            observations: Vec::new(),
            rewards: vec![0.0; n],
            terminated: vec![0; n],
            truncated: vec![0; n],
            infos: Vec::new(),
            final_observations: same_step.then(|| vec![0.0; n * od]),
            final_infos: same_step.then(|| vec![0.0; n * id]),
        };
        let step_one = |(i, ((slot, obs), info)): SlotRow<'_>| -> SlotStep {
            if slot.ended {
                // NEXT_STEP: this step is the reset; the action is ignored.
                slot.env.reset(&mut slot.rng, obs, info);
                slot.ended = false;
                return SlotStep::default();
            }
            let tr = slot.env.step(&actions[i * ad..(i + 1) * ad], &mut slot.rng, obs, info);
            let mut r = SlotStep { reward: tr.reward, terminated: tr.terminated, truncated: tr.truncated, last: None };
            if tr.terminated || tr.truncated {
                if same_step {
                    r.last = Some((obs.to_vec(), info.to_vec()));
                    slot.env.reset(&mut slot.rng, obs, info);
                } else {
                    slot.ended = true;
                }
            }
            r
        };
        fn rows(buf: &mut [f32], n: usize, dim: usize) -> Vec<&mut [f32]> {
            if dim == 0 { (0..n).map(|_| <&mut [f32]>::default()).collect() } else { buf.chunks_mut(dim).collect() }
        }
        let slots = self.slots.iter_mut().zip(rows(&mut self.obs, n, od)).zip(rows(&mut self.info, n, id));
        // Heavy envs (physics) step their copies in parallel across cores;
        // each copy owns its random stream, so the result is the same.
        let results: Vec<SlotStep> = if n > 1 && self.step_cost >= PARALLEL_STEP_COST * n as u32 {
            use rayon::prelude::*;
            let slots: Vec<_> = slots.enumerate().collect();
            slots.into_par_iter().map(step_one).collect()
        } else {
            slots.enumerate().map(step_one).collect()
        };
        for (i, r) in results.into_iter().enumerate() {
            out.rewards[i] = r.reward;
            out.terminated[i] = u8::from(r.terminated);
            out.truncated[i] = u8::from(r.truncated);
            if let (Some((o, f)), Some(fo), Some(fi)) = (r.last, &mut out.final_observations, &mut out.final_infos) {
                fo[i * od..(i + 1) * od].copy_from_slice(&o);
                fi[i * id..(i + 1) * id].copy_from_slice(&f);
            }
        }
        out.observations = self.obs.clone();
        out.infos = self.info.clone();
        Ok(out)
    }
}

/// One env copy's snapshot: the bytes and their state hash.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// The snapshot (`crate::snapshot`'s format).
    pub bytes: Vec<u8>,
    /// Its FNV-1a hash, as 16 hex digits.
    pub hash: String,
}

fn mode_byte(m: AutoresetMode) -> u8 {
    match m {
        AutoresetMode::NextStep => 0,
        AutoresetMode::SameStep => 1,
        AutoresetMode::Disabled => 2,
    }
}

impl Session {
    /// Frames of the copies `envs` (every copy if empty), `width` x `height`
    /// each: [`Session::scenes`], then [`crate::render::rasterize`].
    pub fn render(&self, envs: &[usize], width: u32, height: u32) -> Result<Vec<crate::render::Frame>, EnvError> {
        Ok(self.scenes(envs, width, height)?.iter().map(|s| crate::render::rasterize(s, width, height)).collect())
    }

    /// What frames of the copies `envs` (every copy if empty) would show,
    /// after checking the request: a size outside the bounds, more than
    /// [`crate::render::MAX_PIXELS`] pixels in all, an index that is not a
    /// copy, a session never reset and an env that cannot render are
    /// refused. Cheap (no pixels) and changes nothing, so a server can
    /// rasterise off the session's lock.
    pub fn scenes(&self, envs: &[usize], width: u32, height: u32) -> Result<Vec<crate::render::Scene>, EnvError> {
        use crate::render::{MAX_PIXELS, check_size};
        check_size(width, height)?;
        let n = self.num_envs();
        let all: Vec<usize> = if envs.is_empty() { (0..n).collect() } else { envs.to_vec() };
        if let Some((i, &bad)) = all.iter().enumerate().find(|&(_, &e)| e >= n) {
            return Err(EnvError::InvalidArgument {
                field: format!("env_indices[{i}]"),
                reason: format!("{bad} is not a copy of this session (num_envs = {n})"),
            });
        }
        let pixels = u64::from(width) * u64::from(height) * all.len() as u64;
        if pixels > MAX_PIXELS {
            return Err(EnvError::InvalidArgument {
                field: "width".into(),
                reason: format!(
                    "{} frames of {width} x {height} are {pixels} pixels, more than the {MAX_PIXELS} one response may carry; ask for fewer copies (env_indices) or smaller frames",
                    all.len()
                ),
            });
        }
        if !self.started {
            return Err(EnvError::NotReset { session: self.id.clone(), call: "render" });
        }
        all.iter()
            .map(|&e| {
                self.slots[e].env.scene().ok_or_else(|| EnvError::InvalidArgument {
                    field: "session_id".into(),
                    reason: format!("env {:?} cannot render", self.env_id),
                })
            })
            .collect()
    }

    /// A snapshot of copy `env`: what a one-copy session made by
    /// [`Session::restore`] continues from, bit for bit.
    pub fn snapshot(&self, env: usize) -> Result<Snapshot, EnvError> {
        use crate::snapshot::{Writer, seal};
        let n = self.num_envs();
        let slot = self.slots.get(env).ok_or_else(|| EnvError::InvalidArgument {
            field: "env_index".into(),
            reason: format!("{env} is not a copy of this session (num_envs = {n})"),
        })?;
        if !self.started {
            return Err(EnvError::NotReset { session: self.id.clone(), call: "a snapshot" });
        }
        let state = slot.env.save_state().ok_or_else(|| EnvError::InvalidArgument {
            field: "session_id".into(),
            reason: format!("env {:?} has no snapshots", self.env_id),
        })?;
        let mut w = Writer::new();
        w.str(&self.env_id);
        w.overrides(self.config.values());
        w.overrides(&self.episode_overrides(env));
        w.u8(mode_byte(self.mode));
        w.u64(self.seeds[env]);
        for x in slot.rng.state() {
            w.u64(x);
        }
        w.u8(u8::from(slot.ended));
        let (od, id) = (self.spec.observation.dim(), self.spec.info_keys.len());
        w.f32s(&self.obs[env * od..(env + 1) * od]);
        w.f32s(&self.info[env * id..(env + 1) * id]);
        w.bytes(&state);
        let (bytes, hash) = seal(&w.into_bytes());
        Ok(Snapshot { bytes, hash: format!("{hash:016x}") })
    }

    /// A one-copy session `id` in the state a [`Session::snapshot`] saved,
    /// its env taken from `catalog`. Refuses (with [`EnvError::Snapshot`]
    /// naming the problem) bytes that are not a snapshot, are truncated or
    /// corrupted, come from another format or software version, or hold a
    /// state the env does not accept.
    /// `id` names the session from its env id.
    pub fn restore(
        id: impl FnOnce(&str) -> String,
        catalog: &crate::env::Catalog,
        bytes: &[u8],
    ) -> Result<(Self, String), EnvError> {
        use crate::snapshot::{Reader, bad, open};
        let (body, hash) = open(bytes)?;
        let mut r = Reader::new(body, "snapshot");
        let env_id = r.str()?;
        let kind = catalog.get(&env_id).map_err(|_| bad(format!("its env {env_id:?} is not hosted here")))?;
        let config = r.overrides()?;
        let episode = r.overrides()?;
        let mode = match r.u8()? {
            0 => AutoresetMode::NextStep,
            1 => AutoresetMode::SameStep,
            2 => AutoresetMode::Disabled,
            b => return Err(bad(format!("autoreset mode byte {b} is unknown"))),
        };
        let seed = r.u64()?;
        let rng = [r.u64()?, r.u64()?, r.u64()?, r.u64()?];
        let ended = r.flag()?;
        let (obs, info) = (r.f32s()?, r.f32s()?);
        let state = r.bytes()?;
        r.finish()?;
        let inside = |e: EnvError| bad(format!("its config is refused here: {e}"));
        let mut session = Session::new(id(&env_id), kind.as_ref(), &config, vec![seed], mode).map_err(inside)?;
        if !episode.is_empty() {
            let resolved = session.schema.resolve_episode(&session.config, &episode).map_err(inside)?;
            session.slots[0].env.set_episode_config(&resolved).map_err(inside)?;
            session.slots[0].episode = Some((episode, resolved));
        }
        let slot = &mut session.slots[0];
        slot.rng = crate::rng::Rng::from_state(rng).ok_or_else(|| bad("its random stream state is all zero"))?;
        slot.ended = ended;
        slot.env.load_state(state)?;
        if obs.len() != session.obs.len() || info.len() != session.info.len() {
            return Err(bad(format!(
                "its observation and info rows have {} and {} values, the env's {} and {}",
                obs.len(),
                info.len(),
                session.obs.len(),
                session.info.len()
            )));
        }
        session.obs = obs;
        session.info = info;
        session.started = true;
        Ok((session, format!("{hash:016x}")))
    }
}

impl Session {
    /// The error for an action buffer of `got_bytes` bytes that does not fit.
    pub fn action_shape_error(&self, got_bytes: usize) -> EnvError {
        let ad = self.spec.action.dim();
        EnvError::ActionShape {
            num_envs: self.num_envs(),
            action_dim: ad,
            expected_bytes: self.num_envs() * ad * 4,
            got_bytes,
        }
    }
}
