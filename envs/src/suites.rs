//! The evaluation suites pmtg ships: `envs/suites.toml`, embedded at build
//! time and parsed into [`pmtg_core::eval::SuiteDef`]s (the format is
//! documented in the file itself and in `docs/evaluation.md`).

use std::collections::BTreeMap;

use pmtg_core::eval::{Metric, SuiteDef, Suites};
use pmtg_core::{Catalog, Value};
use serde::Deserialize;

/// The suite file's text, as compiled in.
pub const SUITES_TOML: &str = include_str!("../suites.toml");

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    suite: Vec<RawSuite>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSuite {
    name: String,
    version: u32,
    description: String,
    env: String,
    seeds: Vec<u64>,
    metrics: Vec<String>,
    speed_error_bar: Option<f64>,
    #[serde(default)]
    config: BTreeMap<String, toml::Value>,
}

fn value(suite: &str, key: &str, v: toml::Value) -> Result<Value, String> {
    Ok(match v {
        toml::Value::Boolean(b) => Value::Flag(b),
        toml::Value::Integer(i) => Value::Integer(i),
        toml::Value::Float(x) => Value::Number(x),
        toml::Value::String(s) => Value::Text(s),
        other => return Err(format!("suite {suite}: config.{key}: {other} is not a bool, integer, float or string")),
    })
}

/// Parses a suite file (the format of `envs/suites.toml`) and checks every
/// suite against `catalog`.
pub fn parse(text: &str, catalog: &Catalog) -> Result<Suites, String> {
    let file: File = toml::from_str(text).map_err(|e| format!("suites file: {e}"))?;
    let mut out = Vec::new();
    for raw in file.suite {
        let id = format!("{}-v{}", raw.name, raw.version);
        let metrics = raw
            .metrics
            .iter()
            .map(|m| Metric::parse(m).map_err(|e| format!("suite {id}: metrics: {e}")))
            .collect::<Result<Vec<_>, _>>()?;
        let config =
            raw.config.into_iter().map(|(k, v)| value(&id, &k, v).map(|v| (k, v))).collect::<Result<_, _>>()?;
        let def = SuiteDef {
            name: raw.name,
            version: raw.version,
            description: raw.description,
            env_id: raw.env,
            config,
            seeds: raw.seeds,
            metrics,
            speed_error_bar: raw.speed_error_bar,
        };
        def.check(catalog)?;
        out.push(def);
    }
    Suites::new(out)
}

/// The suites pmtg ships, checked against [`crate::catalog`].
pub fn suites() -> Suites {
    parse(SUITES_TOML, &crate::catalog()).expect("envs/suites.toml is valid (checked by this crate's tests)")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_suites_parse_and_name_the_issue_16_set() {
        let s = suites();
        let ids: Vec<String> = s.all().iter().map(|d| d.id()).collect();
        for want in [
            "figure-eight-pmtg-v1",
            "figure-eight-reactive-v1",
            "figure-eight-reactive-time-v1",
            "minitaur-walk-v1",
            "minitaur-fast-v1",
            "minitaur-bound-v1",
        ] {
            assert!(ids.iter().any(|i| i == want), "{want} missing from {ids:?}");
        }
        assert!(s.get("minitaur-walk-v9").unwrap_err().to_string().contains("minitaur-walk-v1"));
    }

    #[test]
    fn bad_suites_are_refused_naming_the_suite_and_field() {
        let c = crate::catalog();
        let base = "[[suite]]\nname = \"x\"\nversion = 1\ndescription = \"d\"\nenv = \"figure-eight\"\nseeds = [1]\n";
        let e = parse(&format!("{base}metrics = [\"speed\"]\n"), &c).unwrap_err();
        assert!(e.contains("x-v1") && e.contains("speed"), "{e}");
        let e = parse(&format!("{base}metrics = [\"mean_speed_error\"]\n"), &c).unwrap_err();
        assert!(e.contains("forward_speed"), "{e}");
        let e =
            parse(&format!("{base}metrics = [\"return\"]\n[suite.config]\ncontroller = \"nope\"\n"), &c).unwrap_err();
        assert!(e.contains("controller"), "{e}");
        let twice = format!("{base}metrics = [\"return\"]\n{base}metrics = [\"return\"]\n");
        assert!(parse(&twice, &c).unwrap_err().contains("defined twice"));
        let e = parse(&format!("{base}metrics = [\"return\"]\nbar = 1\n"), &c).unwrap_err();
        assert!(e.contains("bar"), "{e}");
    }
}
