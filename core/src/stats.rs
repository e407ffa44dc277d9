//! Running observation statistics (Welford, mergeable), as ARS V2's
//! normaliser uses them; also kept as plain sums and sums of squares for
//! clients that want those.

use serde::{Deserialize, Serialize};

/// Count, mean and sum of squared deviations per element.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunningStats {
    /// Samples seen.
    pub count: f64,
    /// Mean per element.
    pub mean: Vec<f64>,
    /// Sum of squared deviations per element.
    pub m2: Vec<f64>,
}

impl RunningStats {
    /// No samples yet over `dim` elements.
    pub fn new(dim: usize) -> Self {
        Self { count: 0.0, mean: vec![0.0; dim], m2: vec![0.0; dim] }
    }

    /// Adds one sample.
    pub fn push(&mut self, x: &[f32]) {
        self.count += 1.0;
        for ((m, s), &v) in self.mean.iter_mut().zip(&mut self.m2).zip(x) {
            let v = f64::from(v);
            let d = v - *m;
            *m += d / self.count;
            *s += d * (v - *m);
        }
    }

    /// The per-element sums and sums of squares of the samples
    /// (`mean * count` and `m2 + count * mean^2`).
    pub fn sums(&self) -> (Vec<f64>, Vec<f64>) {
        let sum = self.mean.iter().map(|m| m * self.count).collect();
        let sum_sq = self.mean.iter().zip(&self.m2).map(|(m, s)| s + self.count * m * m).collect();
        (sum, sum_sq)
    }

    /// Merges another set of statistics (Chan et al.).
    pub fn merge(&mut self, other: &RunningStats) {
        if other.count == 0.0 {
            return;
        }
        let n = self.count + other.count;
        for i in 0..self.mean.len() {
            let d = other.mean[i] - self.mean[i];
            self.m2[i] += other.m2[i] + d * d * self.count * other.count / n;
            self.mean[i] += d * other.count / n;
        }
        self.count = n;
    }

    /// The std per element; elements that barely vary get 1 (ARS' floor).
    pub fn std(&self) -> Vec<f64> {
        self.m2
            .iter()
            .map(|&s| {
                let var = if self.count > 1.0 { s / self.count } else { 0.0 };
                if var < 1e-8 { 1.0 } else { var.sqrt() }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merge_equals_one_pass() {
        let xs: Vec<[f32; 2]> = (0..100).map(|i| [i as f32 * 0.1, (i as f32).sin()]).collect();
        let mut all = RunningStats::new(2);
        xs.iter().for_each(|x| all.push(x));
        let (mut a, mut b) = (RunningStats::new(2), RunningStats::new(2));
        xs[..37].iter().for_each(|x| a.push(x));
        xs[37..].iter().for_each(|x| b.push(x));
        a.merge(&b);
        for i in 0..2 {
            assert!((a.mean[i] - all.mean[i]).abs() < 1e-12 && (a.m2[i] - all.m2[i]).abs() < 1e-9);
        }
        // The samples are f32 (i * 0.1 is inexact there): the mean is 4.95 to f32 precision.
        assert!((all.mean[0] - 4.95).abs() < 1e-6, "{}", all.mean[0]);
        assert_eq!(RunningStats::new(3).std(), vec![1.0; 3]);
    }
}
