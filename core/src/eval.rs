//! Evaluation suites (issue 16): a named, versioned, fixed benchmark that the
//! server runs, so that figures from any client are comparable.
//!
//! A [`SuiteDef`] is a fixed env config, a fixed list of episode seeds and the
//! metrics to report. An [`Evaluation`] runs one suite: the client only sends
//! actions and receives observations; the evaluation resets between episodes
//! from the suite's seeds itself, so a client can neither reset mid-episode,
//! change the config, nor learn a seed before its episode has ended. At the
//! end [`Evaluation::report`] gives a JSON report with two digests:
//!
//! * `results_digest`: SHA-256 over the suite, the per-episode metrics and
//!   the summary. Equal actions give equal results, whatever the client's
//!   language, so equal `results_digest`s mean equal results.
//! * `digest`: over the whole report (timing and client included), the
//!   report's last member. SHA-256, or HMAC-SHA-256 under the server's report
//!   key: then only the key's holder can make a report that verifies.
//!   [`verify_report`] checks one.
//!
//! The suites themselves are data (`envs/suites.toml`), parsed by `pmtg-envs`.

use std::fmt::Write as _;
use std::sync::Arc;
use std::time::Instant;

use hmac::{Hmac, Mac};
use serde_json::{Value as Json, json};
use sha2::{Digest, Sha256};

use crate::config::{Overrides, Value};
use crate::env::{Catalog, EnvKind};
use crate::error::EnvError;
use crate::session::{AutoresetMode, SeedSpec, Session};
use crate::spec::EnvSpec;

/// The report format's name and version (the report's `format`).
pub const REPORT_FORMAT: &str = "pmtg-eval-report/1";

/// A per-episode metric a suite reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Metric {
    /// The undiscounted return.
    Return,
    /// Control steps.
    Steps,
    /// Whether the episode ended by termination (a fall).
    Fell,
    /// Mean `|forward_speed - target_speed|` over the steps (m/s).
    MeanSpeedError,
    /// The info key `distance` after the last step (the Minitaur: metres along x).
    Distance,
    /// Mean of the info key `distance` over the steps (the figure-eight: to the target).
    MeanTargetDistance,
}

impl Metric {
    /// Every metric, in report order.
    pub const ALL: [Metric; 6] = [
        Metric::Return,
        Metric::Steps,
        Metric::Fell,
        Metric::MeanSpeedError,
        Metric::Distance,
        Metric::MeanTargetDistance,
    ];

    /// The metric's name in suite files and reports.
    pub fn name(self) -> &'static str {
        match self {
            Metric::Return => "return",
            Metric::Steps => "steps",
            Metric::Fell => "fell",
            Metric::MeanSpeedError => "mean_speed_error",
            Metric::Distance => "distance",
            Metric::MeanTargetDistance => "mean_target_distance",
        }
    }

    /// The metric of `name`.
    pub fn parse(name: &str) -> Result<Metric, String> {
        Metric::ALL
            .into_iter()
            .find(|m| m.name() == name)
            .ok_or_else(|| format!("unknown metric {name:?}; known: {:?}", Metric::ALL.map(Metric::name)))
    }

    /// The info keys the metric is computed from.
    fn needs(self) -> &'static [&'static str] {
        match self {
            Metric::Return | Metric::Steps | Metric::Fell => &[],
            Metric::MeanSpeedError => &["forward_speed", "target_speed"],
            Metric::Distance | Metric::MeanTargetDistance => &["distance"],
        }
    }
}

/// One suite: everything that fixes what its figures mean.
#[derive(Debug, Clone, PartialEq)]
pub struct SuiteDef {
    /// The name, e.g. `minitaur-walk`.
    pub name: String,
    /// The version: any change to a suite's definition is a new version.
    pub version: u32,
    /// What it measures, in a sentence.
    pub description: String,
    /// The environment.
    pub env_id: String,
    /// Config overrides (keys not named take the env's defaults).
    pub config: Overrides,
    /// One episode per seed, in this order.
    pub seeds: Vec<u64>,
    /// The per-episode metrics.
    pub metrics: Vec<Metric>,
    /// An episode succeeds if it does not fall and its mean speed error is at
    /// most this (the paper's bar); `None`: no success criterion.
    pub speed_error_bar: Option<f64>,
}

impl SuiteDef {
    /// `name-vVERSION`, the id clients ask for.
    pub fn id(&self) -> String {
        format!("{}-v{}", self.name, self.version)
    }

    /// Checks the suite against the catalog: the env exists, the config
    /// resolves, and the env's info keys have what every metric needs.
    pub fn check(&self, catalog: &Catalog) -> Result<(), String> {
        let id = self.id();
        if self.seeds.is_empty() {
            return Err(format!("suite {id}: no seeds"));
        }
        let kind = catalog.get(&self.env_id).map_err(|e| format!("suite {id}: {e}"))?;
        let (_, spec) = crate::env::describe(kind.as_ref(), &self.config).map_err(|e| format!("suite {id}: {e}"))?;
        for m in &self.metrics {
            for k in m.needs() {
                if !spec.info_keys.iter().any(|x| x == k) {
                    return Err(format!(
                        "suite {id}: metric {} needs info key {k:?}, which env {} lacks",
                        m.name(),
                        self.env_id
                    ));
                }
            }
        }
        if self.speed_error_bar.is_some() && !self.metrics.contains(&Metric::MeanSpeedError) {
            return Err(format!("suite {id}: speed_error_bar needs the metric mean_speed_error"));
        }
        Ok(())
    }
}

/// The suites a server runs, by id.
#[derive(Debug, Clone, Default)]
pub struct Suites(Vec<Arc<SuiteDef>>);

impl Suites {
    /// The suites; ids must be unique.
    pub fn new(suites: Vec<SuiteDef>) -> Result<Self, String> {
        let mut ids: Vec<String> = suites.iter().map(SuiteDef::id).collect();
        ids.sort();
        if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
            return Err(format!("suite {} is defined twice", w[0]));
        }
        Ok(Self(suites.into_iter().map(Arc::new).collect()))
    }

    /// Every suite, in definition order.
    pub fn all(&self) -> &[Arc<SuiteDef>] {
        &self.0
    }

    /// The suite `id` (`name-vN`).
    pub fn get(&self, id: &str) -> Result<Arc<SuiteDef>, EnvError> {
        self.0
            .iter()
            .find(|s| s.id() == id)
            .cloned()
            .ok_or_else(|| EnvError::UnknownSuite { id: id.to_owned(), known: self.0.iter().map(|s| s.id()).collect() })
    }
}

/// One finished episode of an evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeReport {
    /// Its position in the suite.
    pub index: usize,
    /// Its seed (revealed once the episode has ended).
    pub seed: u64,
    /// Undiscounted return.
    pub ret: f64,
    /// Control steps.
    pub steps: u64,
    /// Ended by termination (a fall).
    pub fell: bool,
    /// Mean speed error (m/s), where the suite reports it.
    pub mean_speed_error: Option<f64>,
    /// Final `distance` (m), where the suite reports it.
    pub distance: Option<f64>,
    /// Mean `distance` over the steps, where the suite reports it.
    pub mean_target_distance: Option<f64>,
    /// Met the suite's bar, where it has one.
    pub success: Option<bool>,
}

impl EpisodeReport {
    fn value(&self, m: Metric) -> Json {
        match m {
            Metric::Return => json!(self.ret),
            Metric::Steps => json!(self.steps),
            Metric::Fell => json!(self.fell),
            Metric::MeanSpeedError => json!(self.mean_speed_error),
            Metric::Distance => json!(self.distance),
            Metric::MeanTargetDistance => json!(self.mean_target_distance),
        }
    }
}

/// Running sums of the episode in progress.
#[derive(Debug, Default, Clone)]
struct Running {
    ret: f64,
    steps: u64,
    speed_error: f64,
    target_distance: f64,
    last_distance: f64,
}

/// What one evaluation step gave.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalStep {
    /// The observation to act on next: after an episode's last step, the
    /// next episode's first; empty once the suite is finished.
    pub observation: Vec<f32>,
    /// This step's reward.
    pub reward: f32,
    /// The episode that ended at this step.
    pub ended: Option<EpisodeReport>,
    /// The episode the observation belongs to.
    pub episode_index: usize,
    /// Every episode has ended.
    pub finished: bool,
}

/// Info key positions the metrics read.
#[derive(Debug, Clone, Copy)]
struct InfoIx {
    forward_speed: Option<usize>,
    target_speed: Option<usize>,
    distance: Option<usize>,
}

/// One run of one suite.
#[derive(Debug)]
pub struct Evaluation {
    id: String,
    suite: Arc<SuiteDef>,
    session: Session,
    ix: InfoIx,
    config_json: Json,
    episode: usize,
    running: Running,
    done: Vec<EpisodeReport>,
    total_steps: u64,
    started: Instant,
    wall_seconds: Option<f64>,
}

fn config_json(values: &std::collections::BTreeMap<String, Value>) -> Json {
    let map = values
        .iter()
        .map(|(k, v)| {
            let j = match v {
                Value::Flag(b) => json!(b),
                Value::Integer(i) => json!(i),
                Value::Number(x) => json!(x),
                Value::Text(s) => json!(s),
            };
            (k.clone(), j)
        })
        .collect::<serde_json::Map<_, _>>();
    Json::Object(map)
}

fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().fold(String::with_capacity(bytes.len() * 2), |mut s, b| {
        let _ = write!(s, "{b:02x}");
        s
    })
}

impl Evaluation {
    /// Starts `suite` (of env `kind`) as evaluation `id`: builds its session
    /// and resets the first episode. Returns the first observation.
    pub fn start(
        id: impl Into<String>,
        suite: Arc<SuiteDef>,
        kind: &dyn EnvKind,
    ) -> Result<(Self, Vec<f32>), EnvError> {
        let id = id.into();
        let mut session = Session::new(id.clone(), kind, &suite.config, vec![suite.seeds[0]], AutoresetMode::NextStep)?;
        let first = session.reset(&SeedSpec::Each(vec![suite.seeds[0]]), None)?;
        let keys = &session.spec().info_keys;
        let at = |k: &str| keys.iter().position(|x| x == k);
        let ix =
            InfoIx { forward_speed: at("forward_speed"), target_speed: at("target_speed"), distance: at("distance") };
        let config_json = config_json(session.config().values());
        let eval = Self {
            id,
            suite,
            session,
            ix,
            config_json,
            episode: 0,
            running: Running::default(),
            done: Vec::new(),
            total_steps: 0,
            started: Instant::now(),
            wall_seconds: None,
        };
        Ok((eval, first.observations))
    }

    /// The evaluation's id.
    pub fn id(&self) -> &str {
        &self.id
    }

    /// Its suite.
    pub fn suite(&self) -> &Arc<SuiteDef> {
        &self.suite
    }

    /// The env's spec under the suite's config.
    pub fn spec(&self) -> &EnvSpec {
        self.session.spec()
    }

    /// The session's estimate of one step's cost (physics or not).
    pub fn step_cost_hint(&self) -> std::time::Duration {
        self.session.step_cost_hint()
    }

    /// The episode running now (= the suite's episode count once finished).
    pub fn episode(&self) -> usize {
        self.episode
    }

    /// Every episode has ended.
    pub fn finished(&self) -> bool {
        self.episode >= self.suite.seeds.len()
    }

    /// The episodes that have ended.
    pub fn episodes(&self) -> &[EpisodeReport] {
        &self.done
    }

    /// One step of the running episode with `action` (checked against the
    /// spec like a session's). After the suite's last episode every step is
    /// refused with [`EnvError::EvaluationFinished`].
    pub fn step(&mut self, action: &[f32]) -> Result<EvalStep, EnvError> {
        if self.finished() {
            return Err(EnvError::EvaluationFinished {
                evaluation: self.id.clone(),
                suite: self.suite.id(),
                episodes: self.suite.seeds.len(),
            });
        }
        let out = self.session.step(action)?;
        let reward = out.rewards[0];
        let info = &out.infos;
        let r = &mut self.running;
        r.ret += f64::from(reward);
        r.steps += 1;
        self.total_steps += 1;
        if let (Some(v), Some(t)) = (self.ix.forward_speed, self.ix.target_speed) {
            r.speed_error += f64::from((info[v] - info[t]).abs());
        }
        if let Some(d) = self.ix.distance {
            r.target_distance += f64::from(info[d]);
            r.last_distance = f64::from(info[d]);
        }
        let (terminated, truncated) = (out.terminated[0] != 0, out.truncated[0] != 0);
        if !(terminated || truncated) {
            return Ok(EvalStep {
                observation: out.observations,
                reward,
                ended: None,
                episode_index: self.episode,
                finished: false,
            });
        }
        let ended = self.close_episode(terminated);
        self.episode += 1;
        let observation = if self.finished() {
            self.wall_seconds = Some(self.started.elapsed().as_secs_f64());
            Vec::new()
        } else {
            let seed = self.suite.seeds[self.episode];
            self.session.reset(&SeedSpec::Each(vec![seed]), None)?.observations
        };
        Ok(EvalStep { observation, reward, ended: Some(ended), episode_index: self.episode, finished: self.finished() })
    }

    fn close_episode(&mut self, fell: bool) -> EpisodeReport {
        let r = std::mem::take(&mut self.running);
        let has = |m| self.suite.metrics.contains(&m);
        let n = r.steps.max(1) as f64;
        let mean_speed_error = has(Metric::MeanSpeedError).then_some(r.speed_error / n);
        let e = EpisodeReport {
            index: self.episode,
            seed: self.suite.seeds[self.episode],
            ret: r.ret,
            steps: r.steps,
            fell,
            mean_speed_error,
            distance: has(Metric::Distance).then_some(r.last_distance),
            mean_target_distance: has(Metric::MeanTargetDistance).then_some(r.target_distance / n),
            success: self.suite.speed_error_bar.map(|bar| !fell && mean_speed_error.is_some_and(|x| x <= bar)),
        };
        self.done.push(e.clone());
        e
    }

    /// The report of a finished evaluation: JSON text whose last member is
    /// the `digest` (see the module doc). Refused before the last episode
    /// has ended.
    pub fn report(&self, ctx: &ReportContext<'_>) -> Result<String, EnvError> {
        if !self.finished() {
            return Err(EnvError::EvaluationRunning {
                evaluation: self.id.clone(),
                suite: self.suite.id(),
                episode: self.episode,
                episodes: self.suite.seeds.len(),
            });
        }
        let s = &self.suite;
        let suite = json!({
            "id": s.id(),
            "name": s.name,
            "version": s.version,
            "env": s.env_id,
            "episodes": s.seeds.len(),
            "config_hash": format!("sha256:{}", sha256_hex(self.config_json.to_string().as_bytes())),
            "config": self.config_json,
            "metrics": s.metrics.iter().map(|m| m.name()).collect::<Vec<_>>(),
            "speed_error_bar": s.speed_error_bar,
        });
        let episodes: Vec<Json> = self
            .done
            .iter()
            .map(|e| {
                let mut m = serde_json::Map::new();
                m.insert("index".into(), json!(e.index));
                m.insert("seed".into(), json!(e.seed));
                for metric in &s.metrics {
                    m.insert(metric.name().into(), e.value(*metric));
                }
                if let Some(ok) = e.success {
                    m.insert("success".into(), json!(ok));
                }
                Json::Object(m)
            })
            .collect();
        let summary = summary(&self.done, &s.metrics, s.speed_error_bar.is_some());
        let results = json!({ "suite": suite, "episodes": episodes, "summary": summary });
        let results_digest = format!("sha256:{}", sha256_hex(results.to_string().as_bytes()));
        let wall = self.wall_seconds.unwrap_or(0.0);
        let body = json!({
            "format": REPORT_FORMAT,
            "suite": results["suite"],
            "episodes": results["episodes"],
            "summary": results["summary"],
            "results_digest": results_digest,
            "server": { "software": ctx.server, "protocol": ctx.protocol },
            "client": ctx.client,
            "evaluation_id": self.id,
            "timing": {
                "wall_seconds": wall,
                "steps": self.total_steps,
                "steps_per_second": if wall > 0.0 { self.total_steps as f64 / wall } else { 0.0 },
            },
        });
        Ok(seal(&body.to_string(), ctx.key))
    }
}

/// The mean of each numeric metric over the episodes (`mean_return`,
/// `mean_steps`, `mean_distance`, `mean_speed_error`,
/// `mean_target_distance`), the fall count (`falls`), and `successes` and
/// `success_rate` where there is a bar.
fn summary(done: &[EpisodeReport], metrics: &[Metric], bar: bool) -> Json {
    let mut m = serde_json::Map::new();
    let n = done.len().max(1) as f64;
    m.insert("episodes".into(), json!(done.len()));
    for metric in metrics {
        let v = match metric {
            Metric::Fell => {
                m.insert("falls".into(), json!(done.iter().filter(|e| e.fell).count()));
                continue;
            }
            Metric::Return => done.iter().map(|e| e.ret).sum::<f64>() / n,
            Metric::Steps => done.iter().map(|e| e.steps as f64).sum::<f64>() / n,
            Metric::MeanSpeedError => done.iter().filter_map(|e| e.mean_speed_error).sum::<f64>() / n,
            Metric::Distance => done.iter().filter_map(|e| e.distance).sum::<f64>() / n,
            Metric::MeanTargetDistance => done.iter().filter_map(|e| e.mean_target_distance).sum::<f64>() / n,
        };
        // Per-episode means keep their name (the mean over episodes of a mean).
        let name = metric.name();
        let key = if name.starts_with("mean_") { name.to_owned() } else { format!("mean_{name}") };
        m.insert(key, json!(v));
    }
    if bar {
        let ok = done.iter().filter(|e| e.success == Some(true)).count();
        m.insert("successes".into(), json!(ok));
        m.insert("success_rate".into(), json!(ok as f64 / n));
    }
    Json::Object(m)
}

/// Who made a report, and the key that signs it.
#[derive(Debug, Clone, Copy)]
pub struct ReportContext<'a> {
    /// The software that ran the suite, e.g. `pmtg-server 0.1.0`.
    pub server: &'a str,
    /// Its protocol version.
    pub protocol: &'a str,
    /// What the client said it is (free text, for the record).
    pub client: &'a str,
    /// The report key: `digest` is HMAC-SHA-256 under it; none: SHA-256.
    pub key: Option<&'a [u8]>,
}

const DIGEST_MEMBER: &str = ",\"digest\":\"";

fn digest_of(body: &str, key: Option<&[u8]>) -> String {
    match key {
        Some(k) => {
            let mut mac = Hmac::<Sha256>::new_from_slice(k).expect("HMAC takes a key of any length");
            mac.update(body.as_bytes());
            format!("hmac-sha256:{}", hex(&mac.finalize().into_bytes()))
        }
        None => format!("sha256:{}", sha256_hex(body.as_bytes())),
    }
}

/// Appends the digest of the JSON object `body` as its last member.
fn seal(body: &str, key: Option<&[u8]>) -> String {
    let digest = digest_of(body, key);
    let open = body.strip_suffix('}').expect("a JSON object");
    format!("{open}{DIGEST_MEMBER}{digest}\"}}")
}

/// What [`verify_report`] found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ReportCheck {
    /// The digest matches (`keyed`: HMAC under the given key).
    Valid {
        /// The digest was an HMAC checked with the key.
        keyed: bool,
    },
    /// The digest does not match: the report was edited (or signed with
    /// another key).
    Mismatch,
}

/// Checks a report's `digest` against its text, exactly as the server wrote
/// it (re-serialising the JSON changes the bytes). An HMAC digest needs the
/// key; a SHA-256 one needs none.
pub fn verify_report(text: &str, key: Option<&[u8]>) -> Result<ReportCheck, String> {
    let text = text.trim_end();
    let at = text.rfind(DIGEST_MEMBER).ok_or("no \"digest\" member at the end of the report")?;
    let digest = text[at + DIGEST_MEMBER.len()..]
        .strip_suffix("\"}")
        .ok_or("the report does not end with its \"digest\" member")?;
    let body = format!("{}}}", &text[..at]);
    let keyed = digest.starts_with("hmac-sha256:");
    if keyed && key.is_none() {
        return Err("the digest is an HMAC: verifying it needs the server's report key".into());
    }
    if !keyed && !digest.starts_with("sha256:") {
        return Err(format!("digest {digest:?}: not sha256:HEX or hmac-sha256:HEX"));
    }
    let expected = digest_of(&body, if keyed { key } else { None });
    Ok(if expected == digest { ReportCheck::Valid { keyed } } else { ReportCheck::Mismatch })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seal_and_verify_round_trip_and_catch_edits() {
        let body = json!({"a": 1.5, "b": [1, 2]}).to_string();
        let sealed = seal(&body, None);
        assert_eq!(verify_report(&sealed, None), Ok(ReportCheck::Valid { keyed: false }));
        let edited = sealed.replace("1.5", "1.6");
        assert_eq!(verify_report(&edited, None), Ok(ReportCheck::Mismatch));
        let signed = seal(&body, Some(b"k1"));
        assert_eq!(verify_report(&signed, Some(b"k1")), Ok(ReportCheck::Valid { keyed: true }));
        assert_eq!(verify_report(&signed, Some(b"k2")), Ok(ReportCheck::Mismatch));
        assert!(verify_report(&signed, None).unwrap_err().contains("report key"));
        assert!(verify_report("{}", None).is_err());
        // The sealed text is still one JSON object with the digest in it.
        let v: Json = serde_json::from_str(&sealed).unwrap();
        assert!(v["digest"].as_str().unwrap().starts_with("sha256:"));
    }

    #[test]
    fn metric_names_round_trip() {
        for m in Metric::ALL {
            assert_eq!(Metric::parse(m.name()), Ok(m));
        }
        assert!(Metric::parse("speed").unwrap_err().contains("mean_speed_error"));
    }
}
