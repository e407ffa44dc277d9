//! `pmtg-ars eval --suite`: a saved policy (or the zero or a seeded random
//! policy) on one of the server's evaluation suites (issue 16), and
//! `pmtg-ars verify-report`.
//!
//! With `--target` the server runs the suite and this process only turns
//! observations into actions; without it the same suite code runs
//! in-process (the report then names `pmtg-ars` as its software). Either way
//! the same policy gives the same `results_digest`.

use std::path::{Path, PathBuf};

use super::say;
use crate::policy::{PolicyFile, write_atomic};
use pmtg_core::EnvSpec;
use pmtg_core::eval::{Evaluation, ReportCheck, ReportContext, verify_report};
use pmtg_core::policy::Policy;
use pmtg_core::rng::Rng;

/// A policy as a function from an observation to an action.
type Actor = Box<dyn FnMut(&[f32], &mut [f32]) + Send>;

/// What acts in the suite.
#[derive(Debug)]
pub enum SuitePolicy {
    /// A policy file.
    File(PathBuf),
    /// The middle of the action bounds (0 for symmetric bounds).
    Zero,
    /// Uniform in the action bounds, from this seed.
    Random(u64),
}

impl SuitePolicy {
    /// `zero`, `random[:SEED]` or a policy file path.
    pub fn parse(s: &str) -> Result<Self, String> {
        Ok(match s {
            "zero" => SuitePolicy::Zero,
            "random" => SuitePolicy::Random(0),
            _ if s.starts_with("random:") => SuitePolicy::Random(
                s["random:".len()..]
                    .parse()
                    .map_err(|e| format!("--policy {s:?}: random:SEED needs an integer seed ({e})"))?,
            ),
            _ => SuitePolicy::File(PathBuf::from(s)),
        })
    }

    fn label(&self) -> String {
        match self {
            SuitePolicy::File(p) => p.display().to_string(),
            SuitePolicy::Zero => "zero".into(),
            SuitePolicy::Random(s) => format!("random:{s}"),
        }
    }

    /// The acting function for `spec` (checks a file's env and shapes).
    fn actor(&self, env_id: &str, spec: &EnvSpec) -> Result<Actor, String> {
        let (low, high) = (spec.action.low.clone(), spec.action.high.clone());
        Ok(match self {
            SuitePolicy::Zero => Box::new(move |_, a| {
                for (i, x) in a.iter_mut().enumerate() {
                    *x = (low[i] + high[i]) / 2.0;
                }
            }),
            SuitePolicy::Random(seed) => {
                let mut rng = Rng::new(*seed);
                Box::new(move |_, a| {
                    for (i, x) in a.iter_mut().enumerate() {
                        *x = rng.range(f64::from(low[i]), f64::from(high[i])) as f32;
                    }
                })
            }
            SuitePolicy::File(path) => {
                let p = PolicyFile::load(path)?;
                if p.env != env_id {
                    return Err(format!(
                        "--policy {}: a policy for env {:?}, the suite runs {env_id:?}",
                        path.display(),
                        p.env
                    ));
                }
                let (inputs, outputs) = (spec.observation.dim(), spec.action.dim());
                let params = p.params(inputs, outputs).map_err(|e| {
                    format!(
                        "--policy {}: does not fit the suite's env ({inputs} observations, {outputs} actions): {e}",
                        path.display()
                    )
                })?;
                let mut policy = Policy::new("policy", p.frozen(), params, inputs, &spec.action)
                    .map_err(|e| format!("--policy {}: {e}", path.display()))?;
                Box::new(move |obs, a| policy.act(obs, a))
            }
        })
    }
}

fn episode_line(
    index: u32,
    episodes: u32,
    ret: f64,
    fell: bool,
    err: Option<f64>,
    dist: Option<f64>,
    target: Option<f64>,
) -> String {
    let err = err.map(|v| format!(", speed error {v:.3} m/s")).unwrap_or_default();
    let dist = dist.map(|v| format!(", distance {v:.2} m")).unwrap_or_default();
    let target = target.map(|v| format!(", mean distance to the target {v:.4}")).unwrap_or_default();
    format!("episode {}/{episodes}: return {ret:.2}{}{err}{dist}", index + 1, if fell { " (fell)" } else { "" })
        + &target
}

/// Runs `suite` with `policy` (on `target`, or in-process) and writes the
/// report's text, unchanged, to `report`.
pub fn run(suite: &str, policy: &SuitePolicy, target: Option<&str>, report: &Path) -> Result<(), String> {
    let client = format!("pmtg-ars {} eval, policy {}", env!("CARGO_PKG_VERSION"), policy.label());
    let text = match target {
        Some(t) => remote(suite, policy, t, &client)?,
        None => in_process(suite, policy, &client)?,
    };
    if let Some(dir) = report.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    write_atomic(report, text.as_bytes())?;
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| format!("the report is not JSON: {e}"))?;
    say(&format!("summary: {}", v["summary"]));
    say(&format!("results_digest {}", v["results_digest"].as_str().unwrap_or("?")));
    say(&format!("wrote {}", report.display()));
    Ok(())
}

/// A client of the server at `target` and the suites it runs, with errors naming `--target`.
async fn connect_and_list(
    target: &str,
) -> Result<(pmtg_proto::client::Client, Vec<pmtg_proto::proto::SuiteInfo>), String> {
    let c = pmtg_proto::client::Client::connect(target)
        .await
        .map_err(|e| format!("--target {target}: cannot connect: {e}"))?;
    let suites = c.list_suites().await.map_err(|e| format!("--target {target}: ListSuites: {}", e.message()))?;
    Ok((c, suites))
}

fn remote(suite: &str, policy: &SuitePolicy, target: &str, client: &str) -> Result<String, String> {
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().map_err(|e| e.to_string())?;
    rt.block_on(async {
        let (c, suites) = connect_and_list(target).await?;
        let info = suites.iter().find(|s| s.id == suite).ok_or_else(|| {
            format!(
                "--suite {suite:?}: the server at {target} runs {:?}",
                suites.iter().map(|s| &s.id).collect::<Vec<_>>()
            )
        })?;
        let (_, spec) = c
            .describe(
                &info.env_id,
                &pmtg_proto::codec::overrides_from_proto(info.config.clone()).map_err(|e| e.to_string())?,
            )
            .await
            .map_err(|e| format!("--target {target}: DescribeEnv: {}", e.message()))?;
        let mut act = policy.actor(&info.env_id, &spec)?;
        let n = info.episodes;
        say(&format!("suite {suite} on {target}: {n} episodes, {}", info.description));
        c.evaluate(
            suite,
            client,
            |o, a| act(o, a),
            |m| {
                say(&episode_line(
                    m.index,
                    n,
                    m.episode_return,
                    m.fell,
                    m.mean_speed_error,
                    m.distance,
                    m.mean_target_distance,
                ))
            },
        )
        .await
        .map_err(|e| format!("--suite {suite}: {}", e.message()))
    })
}

fn in_process(suite: &str, policy: &SuitePolicy, client: &str) -> Result<String, String> {
    let suites = pmtg_envs::suites::suites();
    let def = suites.get(suite).map_err(|e| format!("--suite: {e}"))?;
    let catalog = pmtg_envs::catalog();
    let kind = catalog.get(&def.env_id).map_err(|e| e.to_string())?;
    let (mut e, mut obs) = Evaluation::start("in-process", def.clone(), kind.as_ref()).map_err(|e| e.to_string())?;
    let mut act = policy.actor(&def.env_id, e.spec())?;
    let n = def.seeds.len() as u32;
    say(&format!("suite {suite} in-process: {n} episodes, {}", def.description));
    let mut action = vec![0.0f32; e.spec().action.dim()];
    while !e.finished() {
        act(&obs, &mut action);
        let s = e.step(&action).map_err(|e| e.to_string())?;
        if let Some(m) = &s.ended {
            say(&episode_line(
                m.index as u32,
                n,
                m.ret,
                m.fell,
                m.mean_speed_error,
                m.distance,
                m.mean_target_distance,
            ));
        }
        obs = s.observation;
    }
    let server = format!("pmtg-ars {} (in-process)", env!("CARGO_PKG_VERSION"));
    let ctx = ReportContext { server: &server, protocol: pmtg_proto::PROTOCOL_VERSION, client, key: None };
    e.report(&ctx).map_err(|e| e.to_string())
}

/// `pmtg-ars suites`: one line per suite (to stdout).
pub fn list(target: Option<&str>) -> Result<(), String> {
    let rows: Vec<(String, String, u32, String)> = match target {
        Some(t) => {
            let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().map_err(|e| e.to_string())?;
            rt.block_on(async {
                let (_, s) = connect_and_list(t).await?;
                Ok::<_, String>(s.into_iter().map(|s| (s.id, s.env_id, s.episodes, s.description)).collect())
            })?
        }
        None => pmtg_envs::suites::suites()
            .all()
            .iter()
            .map(|s| (s.id(), s.env_id.clone(), s.seeds.len() as u32, s.description.clone()))
            .collect(),
    };
    let mut out = String::new();
    for (id, env, n, d) in rows {
        out += &format!("{id:<30} {env:<13} {n:>3} episodes  {d}\n");
    }
    #[allow(clippy::print_stdout)]
    {
        print!("{out}");
    }
    Ok(())
}

/// `pmtg-ars verify-report`: checks a report's digest (an HMAC one with the key file).
pub fn verify(report: &Path, key_file: Option<&Path>) -> Result<(), String> {
    let text = std::fs::read_to_string(report).map_err(|e| format!("{}: {e}", report.display()))?;
    let key = key_file.map(|k| std::fs::read(k).map_err(|e| format!("--key-file {}: {e}", k.display()))).transpose()?;
    match verify_report(&text, key.as_deref()).map_err(|e| format!("{}: {e}", report.display()))? {
        ReportCheck::Valid { keyed } => {
            say(&format!(
                "{}: digest valid ({})",
                report.display(),
                if keyed { "HMAC-SHA-256 under the key" } else { "SHA-256" }
            ));
            Ok(())
        }
        ReportCheck::Mismatch => {
            Err(format!("{}: digest MISMATCH: the report was edited or signed with another key", report.display()))
        }
    }
}
