//! The PMTG layer (the paper's section 3): the policy's action is the
//! residual `u_fb` followed by the TG's parameters; the controller output is
//! `u = u_tg + u_fb`; the observation is extended by the TG phase as
//! `(sin phi, cos phi)`.

use crate::spec::TensorSpec;
use crate::tg::TrajectoryGenerator;

/// Wraps a trajectory generator and applies the PMTG action split.
#[derive(Debug, Clone)]
pub struct PmtgLayer<T: TrajectoryGenerator> {
    tg: T,
    residual_dim: usize,
    params: Vec<f64>,
    u_tg: Vec<f64>,
}

impl<T: TrajectoryGenerator> PmtgLayer<T> {
    /// A layer over `tg` whose residual has the TG's output dimension.
    pub fn new(tg: T) -> Self {
        let residual_dim = tg.output_dim();
        let n = tg.params().len();
        Self { tg, residual_dim, params: vec![0.0; n], u_tg: vec![0.0; residual_dim] }
    }

    /// The policy's action spec: the residual's elements, then the TG parameters.
    pub fn action_spec(&self, residual: &TensorSpec) -> TensorSpec {
        assert_eq!(residual.dim(), self.residual_dim, "residual spec must match the TG output");
        let mut spec = residual.clone();
        spec.name = "action".to_owned();
        let p: Vec<(&str, f32, f32)> = self.tg.params().iter().map(|p| (p.name, p.low, p.high)).collect();
        spec.extend(&TensorSpec::from_elements("tg", &p));
        spec
    }

    /// The observation elements the layer appends.
    pub fn observation_extension() -> TensorSpec {
        TensorSpec::from_elements("tg", &[("tg_phase_sin", -1.0, 1.0), ("tg_phase_cos", -1.0, 1.0)])
    }

    /// Writes the layer's state (TG, last parameters and output) for a snapshot.
    pub fn save(&self, w: &mut crate::snapshot::Writer) {
        self.tg.save(w);
        w.f64s(&self.params);
        w.f64s(&self.u_tg);
    }

    /// Reads what [`PmtgLayer::save`] wrote.
    pub fn load(&mut self, r: &mut crate::snapshot::Reader<'_>) -> Result<(), crate::error::EnvError> {
        self.tg.load(r)?;
        self.params = r.f64s_exact(self.params.len(), "TG parameters")?;
        self.u_tg = r.f64s_exact(self.u_tg.len(), "TG output")?;
        Ok(())
    }

    /// Restarts the TG.
    pub fn reset(&mut self) {
        self.tg.reset();
        self.u_tg.iter_mut().for_each(|v| *v = 0.0);
    }

    /// Advances the TG with the parameters in `action` and writes
    /// `u = u_tg + u_fb` into `u`.
    pub fn control(&mut self, action: &[f32], dt: f64, u: &mut [f64]) {
        let (residual, params) = action.split_at(self.residual_dim);
        for (p, a) in self.params.iter_mut().zip(params) {
            *p = f64::from(*a);
        }
        self.tg.step(&self.params, dt, &mut self.u_tg);
        for ((u, tg), fb) in u.iter_mut().zip(&self.u_tg).zip(residual) {
            *u = tg + f64::from(*fb);
        }
    }

    /// Writes `(sin phi, cos phi)` into `out[0..2]`.
    pub fn write_phase(&self, out: &mut [f32]) {
        let phi = self.tg.phase();
        out[0] = phi.sin() as f32;
        out[1] = phi.cos() as f32;
    }

    /// The TG's last output.
    pub fn u_tg(&self) -> &[f64] {
        &self.u_tg
    }

    /// The TG parameters of the last step (zero before the first).
    pub fn params(&self) -> &[f64] {
        &self.params
    }

    /// The TG.
    pub fn tg(&self) -> &T {
        &self.tg
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tg::FigureEightTg;

    #[test]
    fn output_is_tg_plus_residual_and_phase_is_observed() {
        let mut layer = PmtgLayer::new(FigureEightTg::new(1.0, 1.0));
        let residual = TensorSpec::from_elements("r", &[("u_fb_x", -1.0, 1.0), ("u_fb_y", -1.0, 1.0)]);
        let spec = layer.action_spec(&residual);
        assert_eq!(spec.element_names, ["u_fb_x", "u_fb_y", "tg_amplitude_x", "tg_amplitude_y"]);
        let mut u = [0.0; 2];
        layer.control(&[0.1, -0.2, 1.0, 1.0], 0.25, &mut u); // phi = pi/2: u_tg = (1, 0)
        assert!((u[0] - 1.1).abs() < 1e-7 && (u[1] + 0.2).abs() < 1e-7, "{u:?}");
        let mut obs = [0.0f32; 2];
        layer.write_phase(&mut obs);
        assert!((obs[0] - 1.0).abs() < 1e-7 && obs[1].abs() < 1e-7);
    }
}
