//! `pmtg-ars optimize-tg`: the open-loop TG search ([`crate::tgopt`]) with its
//! outputs: `tg.toml` (the best so far, after every generation) and
//! `generations.csv`.

use std::path::PathBuf;
use std::time::Instant;

use super::{read_file_config, say};
use crate::policy::write_atomic;
use pmtg_core::config::parse_overrides;
use pmtg_core::{Overrides, Value};

#[derive(Debug, clap::Args)]
pub struct OptimizeTgArgs {
    /// Base env config KEY=VALUE (repeatable), e.g. --config gait=bound.
    #[arg(long = "config", value_name = "KEY=VALUE")]
    pub config: Vec<String>,
    /// A TOML file whose [env] table is the base config (flags override it).
    #[arg(long)]
    pub config_file: Option<PathBuf>,
    /// Keep this key at its base value instead of searching it (repeatable):
    /// one of tg_swing_center, tg_extension_amplitude, tg_extension_difference,
    /// tg_swing_fraction, tg_nominal_frequency, tg_nominal_amplitude, tg_nominal_height.
    #[arg(long = "fix", value_name = "KEY")]
    pub fix: Vec<String>,
    /// Generations.
    #[arg(long, default_value_t = 20)]
    pub generations: usize,
    /// Candidates per generation.
    #[arg(long, default_value_t = 16)]
    pub population: usize,
    /// Best candidates the next generation is drawn around.
    #[arg(long, default_value_t = 4)]
    pub elite: usize,
    /// Initial spread, as a fraction of each key's search range.
    #[arg(long, default_value_t = 0.2)]
    pub sigma: f64,
    /// Search seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Episodes per candidate (seeds 0, 1, ...).
    #[arg(long, default_value_t = 2)]
    pub episodes: u64,
    /// Episode length (s) unless the config sets episode_seconds.
    #[arg(long, default_value_t = 10.0)]
    pub episode_seconds: f64,
    /// Forward speed (m/s) the nominal gait should walk at; distance beyond
    /// it counts against a candidate. Default: as far as possible.
    #[arg(long)]
    pub target_speed: Option<f64>,
    /// Output folder: tg.toml (the best so far, after every generation) and generations.csv.
    #[arg(long, default_value = "runs/tg")]
    pub out: PathBuf,
}

/// Runs the search and writes its files into `a.out`.
pub fn run(a: OptimizeTgArgs) -> Result<(), String> {
    use crate::tgopt::{DIMS, Search};
    let mut base: Overrides = match &a.config_file {
        Some(p) => read_file_config(p)?.env.unwrap_or_default(),
        None => Overrides::new(),
    };
    parse_overrides(&a.config, "--config", &mut base)?;
    base.entry("episode_seconds".into()).or_insert(Value::Number(a.episode_seconds));
    for k in &a.fix {
        if !DIMS.iter().any(|d| d.key == k) {
            let known: Vec<&str> = DIMS.iter().map(|d| d.key).collect();
            return Err(format!("--fix {k:?}: not a searched key; one of {}", known.join(", ")));
        }
    }
    let search = Search {
        generations: a.generations,
        population: a.population,
        elite: a.elite,
        sigma: a.sigma,
        seed: a.seed,
        episode_seeds: (0..a.episodes).collect(),
        base,
        dims: DIMS.iter().copied().filter(|d| !a.fix.iter().any(|k| k == d.key)).collect(),
        target_speed: a.target_speed,
    };
    let catalog = pmtg_envs::catalog();
    let kind = catalog.get("minitaur").map_err(|e| e.to_string())?.clone();
    let resolved = search.validate(kind.as_ref())?;
    std::fs::create_dir_all(&a.out).map_err(|e| format!("{}: {e}", a.out.display()))?;
    let keys: Vec<&str> = search.dims.iter().map(|d| d.key).collect();
    say(&format!(
        "optimize-tg: {} generations x {} candidates x {} episodes of {} s{}, searching {}",
        a.generations,
        a.population,
        a.episodes,
        resolved.number("episode_seconds"),
        a.target_speed.map(|v| format!(" at target speed {v} m/s")).unwrap_or_default(),
        keys.join(", ")
    ));
    let start = Instant::now();
    let mut csv =
        format!("generation,wall_seconds,mean_score,best_score,best_distance,best_falls,{}\n", keys.join(","));
    let cmdline = std::env::args().collect::<Vec<_>>().join(" ");
    let result = search.run(&kind, |g| {
        let b = &g.best;
        csv += &format!(
            "{},{:.2},{:.4},{:.4},{:.4},{},{}\n",
            g.index,
            start.elapsed().as_secs_f64(),
            g.mean_score,
            b.score,
            b.distance,
            b.falls,
            b.values.iter().map(|v| format!("{v:.6}")).collect::<Vec<_>>().join(",")
        );
        let e = &g.best_ever;
        let header = format!(
            "pmtg-ars optimize-tg, generation {}/{}: best score {:.4} (mean forward distance {:.3} m over {} episodes, {} falls)\ncommand: {cmdline}",
            g.index, a.generations, e.score, e.distance, a.episodes, e.falls
        );
        let _ = write_atomic(&a.out.join("tg.toml"), search.result_toml(e, &header).as_bytes());
        let _ = write_atomic(&a.out.join("generations.csv"), csv.as_bytes());
        say(&format!(
            "generation {}: mean score {:.3}, best {:.3} ({:.3} m, {} falls), best so far {:.3} [{:.0} s]",
            g.index,
            g.mean_score,
            b.score,
            b.distance,
            b.falls,
            e.score,
            start.elapsed().as_secs_f64()
        ));
    })?;
    let pairs: Vec<String> = keys.iter().zip(&result.values).map(|(k, v)| format!("{k} = {v:.4}")).collect();
    say(&format!(
        "best: score {:.4}, forward {:.3} m, {} falls: {}; wrote {}",
        result.score,
        result.distance,
        result.falls,
        pairs.join(", "),
        a.out.join("tg.toml").display()
    ));
    Ok(())
}
