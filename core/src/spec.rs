//! Observation and action specs.

/// Bounds and element names of a flat float32 vector.
#[derive(Debug, Clone, PartialEq)]
pub struct TensorSpec {
    /// "observation" or "action".
    pub name: String,
    /// Lower bound per element (finite).
    pub low: Vec<f32>,
    /// Upper bound per element (finite).
    pub high: Vec<f32>,
    /// A name per element.
    pub element_names: Vec<String>,
}

impl TensorSpec {
    /// Builds a spec from `(name, low, high)` triples.
    pub fn from_elements(name: &str, elements: &[(&str, f32, f32)]) -> Self {
        Self {
            name: name.to_owned(),
            low: elements.iter().map(|e| e.1).collect(),
            high: elements.iter().map(|e| e.2).collect(),
            element_names: elements.iter().map(|e| e.0.to_owned()).collect(),
        }
    }

    /// Number of elements.
    pub fn dim(&self) -> usize {
        self.low.len()
    }

    /// Appends the elements of `other` (used by the PMTG layer).
    pub fn extend(&mut self, other: &TensorSpec) {
        self.low.extend_from_slice(&other.low);
        self.high.extend_from_slice(&other.high);
        self.element_names.extend(other.element_names.iter().cloned());
    }

    /// Clamps `values` into the bounds (observations are kept inside their spec).
    pub fn clamp(&self, values: &mut [f32]) {
        for ((v, lo), hi) in values.iter_mut().zip(&self.low).zip(&self.high) {
            *v = v.clamp(*lo, *hi);
        }
    }

    /// Whether `values` lie within the bounds (and are finite).
    pub fn contains(&self, values: &[f32]) -> bool {
        values.len() == self.dim()
            && values.iter().zip(&self.low).zip(&self.high).all(|((v, lo), hi)| v.is_finite() && v >= lo && v <= hi)
    }
}

/// The specs of one environment under one configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvSpec {
    /// Observation of one copy.
    pub observation: TensorSpec,
    /// Action of one copy.
    pub action: TensorSpec,
    /// Names of the per-step info values.
    pub info_keys: Vec<String>,
    /// Episode length in control steps (truncated there).
    pub max_episode_steps: u32,
    /// Simulated seconds per control step.
    pub control_dt: f64,
}
