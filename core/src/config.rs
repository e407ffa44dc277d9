//! Environment configuration: a schema of typed keys with defaults and
//! bounds, and the validated [`Config`] resolved from client overrides.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::error::EnvError;

/// One configuration value as clients send it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Value {
    /// A boolean.
    Flag(bool),
    /// A whole number.
    Integer(i64),
    /// A real number.
    Number(f64),
    /// A string (choice keys).
    Text(String),
}

impl Value {
    /// A value typed on a command line (`--config KEY=VALUE`): `true` /
    /// `false` a flag, then a whole number, then a real number, else text.
    /// The schema converts an integer where a number is expected.
    pub fn parse_cli(s: &str) -> Self {
        match s {
            "true" => Value::Flag(true),
            "false" => Value::Flag(false),
            _ => s
                .parse::<i64>()
                .map(Value::Integer)
                .or_else(|_| s.parse::<f64>().map(Value::Number))
                .unwrap_or_else(|_| Value::Text(s.to_owned())),
        }
    }

    fn describe(&self) -> String {
        match self {
            Value::Number(v) => format!("number {v}"),
            Value::Integer(v) => format!("integer {v}"),
            Value::Text(v) => format!("string {v:?}"),
            Value::Flag(v) => format!("bool {v}"),
        }
    }
}

/// Client-given overrides, by key.
pub type Overrides = BTreeMap<String, Value>;

/// Adds command-line `KEY=VALUE` pairs to `into` (later pairs win); `flag`
/// names the option in the error, e.g. `--config`.
pub fn parse_overrides(pairs: &[String], flag: &str, into: &mut Overrides) -> Result<(), String> {
    for p in pairs {
        let (k, v) = p.split_once('=').ok_or_else(|| format!("{flag} {p:?}: expected KEY=VALUE"))?;
        into.insert(k.trim().to_owned(), Value::parse_cli(v.trim()));
    }
    Ok(())
}

/// The type, default and bounds of one key.
#[derive(Debug, Clone, PartialEq)]
pub enum KeyKind {
    /// A real number in `[min, max]`.
    Number { default: f64, min: f64, max: f64 },
    /// A whole number in `[min, max]`.
    Integer { default: i64, min: i64, max: i64 },
    /// One of `choices`.
    Choice { default: &'static str, choices: &'static [&'static str] },
    /// A boolean.
    Flag { default: bool },
}

/// One configuration key of an environment.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigKey {
    /// The key.
    pub name: &'static str,
    /// What it does, with units.
    pub description: &'static str,
    /// Type, default and bounds.
    pub kind: KeyKind,
    /// The key may change between episodes of a session (a reset's episode
    /// config); all others are fixed when the session is created.
    pub per_episode: bool,
}

impl ConfigKey {
    /// A real-valued key.
    pub const fn number(name: &'static str, description: &'static str, default: f64, min: f64, max: f64) -> Self {
        Self { name, description, kind: KeyKind::Number { default, min, max }, per_episode: false }
    }
    /// An integer key.
    pub const fn integer(name: &'static str, description: &'static str, default: i64, min: i64, max: i64) -> Self {
        Self { name, description, kind: KeyKind::Integer { default, min, max }, per_episode: false }
    }
    /// A choice key.
    pub const fn choice(
        name: &'static str,
        description: &'static str,
        default: &'static str,
        choices: &'static [&'static str],
    ) -> Self {
        Self { name, description, kind: KeyKind::Choice { default, choices }, per_episode: false }
    }
    /// A boolean key.
    pub const fn flag(name: &'static str, description: &'static str, default: bool) -> Self {
        Self { name, description, kind: KeyKind::Flag { default }, per_episode: false }
    }

    /// The same key, allowed to change between episodes.
    pub const fn per_episode(mut self) -> Self {
        self.per_episode = true;
        self
    }

    /// The default value.
    pub fn default_value(&self) -> Value {
        match &self.kind {
            KeyKind::Number { default, .. } => Value::Number(*default),
            KeyKind::Integer { default, .. } => Value::Integer(*default),
            KeyKind::Choice { default, .. } => Value::Text((*default).to_owned()),
            KeyKind::Flag { default } => Value::Flag(*default),
        }
    }

    /// Checks a client value against this key, normalising an integer given
    /// for a number key.
    fn validate(&self, value: &Value) -> Result<Value, EnvError> {
        let key = self.name.to_owned();
        let wrong = |expected: &'static str| EnvError::ConfigType { key: key.clone(), expected, got: value.describe() };
        match (&self.kind, value) {
            (KeyKind::Number { min, max, .. }, Value::Number(_) | Value::Integer(_)) => {
                let v = match value {
                    Value::Number(v) => *v,
                    Value::Integer(v) => *v as f64,
                    _ => unreachable!(),
                };
                if !v.is_finite() || v < *min || v > *max {
                    return Err(EnvError::ConfigRange { key, value: v, min: *min, max: *max });
                }
                Ok(Value::Number(v))
            }
            (KeyKind::Number { .. }, _) => Err(wrong("a number")),
            (KeyKind::Integer { min, max, .. }, Value::Integer(v)) => {
                if v < min || v > max {
                    return Err(EnvError::ConfigRange { key, value: *v as f64, min: *min as f64, max: *max as f64 });
                }
                Ok(Value::Integer(*v))
            }
            (KeyKind::Integer { .. }, _) => Err(wrong("an integer")),
            (KeyKind::Choice { choices, .. }, Value::Text(t)) => {
                if !choices.contains(&t.as_str()) {
                    return Err(EnvError::ConfigChoice {
                        key,
                        value: t.clone(),
                        choices: choices.iter().map(|c| (*c).to_owned()).collect(),
                    });
                }
                Ok(Value::Text(t.clone()))
            }
            (KeyKind::Choice { .. }, _) => Err(wrong("a string (choice)")),
            (KeyKind::Flag { .. }, Value::Flag(b)) => Ok(Value::Flag(*b)),
            (KeyKind::Flag { .. }, _) => Err(wrong("a bool")),
        }
    }
}

/// The keys an environment accepts.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigSchema {
    /// The environment id (for error messages).
    pub env: &'static str,
    /// Every key, in documentation order.
    pub keys: Vec<ConfigKey>,
}

impl ConfigSchema {
    /// Validates `overrides` and fills in defaults. Fails on the first
    /// unknown key, wrong type or out-of-range value (keys in sorted order).
    pub fn resolve(&self, overrides: &Overrides) -> Result<Config, EnvError> {
        let mut values: BTreeMap<String, Value> =
            self.keys.iter().map(|k| (k.name.to_owned(), k.default_value())).collect();
        for (name, value) in overrides {
            let key = self.key(name)?;
            values.insert(name.clone(), key.validate(value)?);
        }
        Ok(Config { values })
    }

    /// The key `name`, or the error listing the known keys.
    fn key(&self, name: &str) -> Result<&ConfigKey, EnvError> {
        self.keys.iter().find(|k| k.name == name).ok_or_else(|| EnvError::UnknownConfigKey {
            env: self.env.to_owned(),
            key: name.to_owned(),
            known: self.keys.iter().map(|k| k.name.to_owned()).collect(),
        })
    }

    /// The keys that may change between episodes.
    pub fn per_episode_keys(&self) -> impl Iterator<Item = &ConfigKey> {
        self.keys.iter().filter(|k| k.per_episode)
    }

    /// One episode's config: `base` (a session's resolved config) with
    /// `overrides` of per-episode keys, each checked like a creation-time
    /// key. A key that exists but is fixed per session is refused by name.
    pub fn resolve_episode(&self, base: &Config, overrides: &Overrides) -> Result<Config, EnvError> {
        let mut values = base.values.clone();
        for (name, value) in overrides {
            let key = self.key(name)?;
            if !key.per_episode {
                return Err(EnvError::NotPerEpisode {
                    env: self.env.to_owned(),
                    key: name.clone(),
                    per_episode: self.per_episode_keys().map(|k| k.name.to_owned()).collect(),
                });
            }
            values.insert(name.clone(), key.validate(value)?);
        }
        Ok(Config { values })
    }
}

/// A validated configuration: every key of the schema, defaults filled in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Config {
    values: BTreeMap<String, Value>,
}

impl Config {
    /// A config resolved elsewhere (a server's `DescribeEnv` answer: every
    /// schema key, checked there), taken as it is.
    pub fn from_resolved(values: BTreeMap<String, Value>) -> Self {
        Self { values }
    }

    /// All values, by key.
    pub fn values(&self) -> &BTreeMap<String, Value> {
        &self.values
    }

    fn get(&self, key: &str) -> &Value {
        // Resolved configs hold every schema key; a miss is a bug in an env.
        self.values.get(key).unwrap_or_else(|| panic!("config key {key:?} is not in the schema"))
    }

    /// A number key's value.
    pub fn number(&self, key: &str) -> f64 {
        match self.get(key) {
            Value::Number(v) => *v,
            Value::Integer(v) => *v as f64,
            other => panic!("config key {key:?} is not a number: {other:?}"),
        }
    }

    /// An integer key's value.
    pub fn integer(&self, key: &str) -> i64 {
        match self.get(key) {
            Value::Integer(v) => *v,
            other => panic!("config key {key:?} is not an integer: {other:?}"),
        }
    }

    /// A choice key's value.
    pub fn choice(&self, key: &str) -> &str {
        match self.get(key) {
            Value::Text(v) => v,
            other => panic!("config key {key:?} is not a choice: {other:?}"),
        }
    }

    /// A boolean key's value.
    pub fn flag(&self, key: &str) -> bool {
        match self.get(key) {
            Value::Flag(v) => *v,
            other => panic!("config key {key:?} is not a bool: {other:?}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn command_line_values_and_pairs() {
        assert_eq!(Value::parse_cli("true"), Value::Flag(true));
        assert_eq!(Value::parse_cli("3"), Value::Integer(3));
        assert_eq!(Value::parse_cli("0.25"), Value::Number(0.25));
        assert_eq!(Value::parse_cli("bound"), Value::Text("bound".into()));
        let mut o = Overrides::new();
        parse_overrides(&["v_max = 0.8".into(), "gait=bound".into()], "--config", &mut o).unwrap();
        assert_eq!(o["v_max"], Value::Number(0.8));
        let err = parse_overrides(&["v_max".into()], "--set", &mut o).unwrap_err();
        assert!(err.contains("--set") && err.contains("KEY=VALUE"), "{err}");
    }

    fn schema() -> ConfigSchema {
        ConfigSchema {
            env: "t",
            keys: vec![
                ConfigKey::number("gain", "g", 1.0, 0.0, 2.0),
                ConfigKey::integer("steps", "s", 10, 1, 100),
                ConfigKey::choice("mode", "m", "a", &["a", "b"]),
                ConfigKey::flag("on", "o", true),
            ],
        }
    }

    #[test]
    fn defaults_fill_in_and_integers_widen_to_numbers() {
        let mut o = Overrides::new();
        o.insert("gain".into(), Value::Integer(2));
        let c = schema().resolve(&o).unwrap();
        assert_eq!(c.number("gain"), 2.0);
        assert_eq!(c.integer("steps"), 10);
        assert_eq!(c.choice("mode"), "a");
        assert!(c.flag("on"));
    }

    #[test]
    fn errors_name_key_value_and_bound() {
        let s = schema();
        let one = |k: &str, v: Value| s.resolve(&Overrides::from([(k.to_owned(), v)])).unwrap_err().to_string();
        assert_eq!(one("gain", Value::Number(3.5)), "config.gain: value 3.5 is outside the allowed range [0, 2]");
        assert_eq!(one("gain", Value::Number(f64::NAN)), "config.gain: value NaN is outside the allowed range [0, 2]");
        assert_eq!(one("steps", Value::Number(1.5)), "config.steps: expected an integer, got number 1.5");
        assert_eq!(one("steps", Value::Integer(0)), "config.steps: value 0 is outside the allowed range [1, 100]");
        assert_eq!(one("mode", Value::Text("c".into())), r#"config.mode: "c" is not one of ["a", "b"]"#);
        assert_eq!(one("on", Value::Integer(1)), "config.on: expected a bool, got integer 1");
        let e = one("nope", Value::Flag(true));
        assert!(e.contains("unknown key \"nope\"") && e.contains("\"gain\""), "{e}");
    }
}
