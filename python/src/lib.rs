//! `rlshape_envs._native`: the project's environments ([`envs`]) for Python, stepped in
//! Rust. The package's Python part (`rlshape_envs/__init__.py`) wraps these classes as
//! Gymnasium environments and registers their ids; this part only moves numbers:
//! observations as the exact `float64` values (the Python side casts them to `float32`
//! as Gymnasium's MountainCar does), and every bad argument as a `ValueError`.

use envs::{AnyEnv, Env, EnvId, EnvSpec, EpisodeSummary, Metrics};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn spec(env_id: &str, scenario: &str) -> PyResult<EnvSpec> {
    let id: EnvId = env_id.parse().map_err(|_| {
        let ids: Vec<&str> = EnvId::ALL.iter().map(|id| id.name()).collect();
        PyValueError::new_err(format!("unknown env id '{env_id}'; the ids are {}", ids.join(", ")))
    })?;
    EnvSpec::new(id, scenario).map_err(|e| PyValueError::new_err(e.to_string()))
}

fn observation(env: &AnyEnv) -> Vec<f64> {
    let mut out = vec![0.0; env.observation_len()];
    env.observe_exact(&mut out);
    out
}

/// Bounds every observation of `env` keeps: the track and speed limit for MountainCar,
/// none for the temperature task.
fn bounds(env: &AnyEnv) -> (Vec<f64>, Vec<f64>) {
    match env {
        AnyEnv::MountainCar(car) => {
            let p = car.params();
            let speed = envs::mountain_car::MAX_SPEED;
            (vec![p.min_position, -speed], vec![p.max_position, speed])
        }
        AnyEnv::TempReg(_) => {
            let n = env.observation_len();
            (vec![f64::NEG_INFINITY; n], vec![f64::INFINITY; n])
        }
    }
}

/// The episode so far, as the metrics see it.
fn summary<'py>(py: Python<'py>, episode: &EpisodeSummary) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    match episode {
        EpisodeSummary::MountainCar(e) => {
            dict.set_item("start_position", e.start_position)?;
            dict.set_item("steps", e.steps)?;
            dict.set_item("reached_goal", e.reached_goal)?;
        }
        EpisodeSummary::TempReg(e) => {
            dict.set_item("steps", e.steps)?;
            dict.set_item("in_target_steps", e.in_target_steps)?;
            dict.set_item("in_shown_target_steps", e.in_shown_target_steps)?;
            dict.set_item("switches", e.switches)?;
            dict.set_item("preheated_switches", e.preheated_switches)?;
            dict.set_item("preheated_switches_1deg", e.preheated_switches_1deg)?;
            dict.set_item("heater_steps", e.heater_steps)?;
            dict.set_item("cooler_steps", e.cooler_steps)?;
            dict.set_item("window_steps", e.window_steps)?;
        }
    }
    Ok(dict)
}

/// One environment: an env id (`mountaincar-v1`, `tempreg-v4.1`, …) and a scenario.
#[pyclass(module = "rlshape_envs._native")]
struct NativeEnv {
    env: AnyEnv,
    metrics: Metrics,
}

#[pymethods]
impl NativeEnv {
    #[new]
    fn new(env_id: &str, scenario: &str) -> PyResult<Self> {
        let env = spec(env_id, scenario)?.build(0);
        let metrics = Metrics::for_env(&env);
        Ok(Self { env, metrics })
    }

    /// Values per observation.
    #[getter]
    fn observation_len(&self) -> usize {
        self.env.observation_len()
    }

    /// Number of actions.
    #[getter]
    fn action_count(&self) -> usize {
        self.env.action_count()
    }

    /// (low, high): what every observation stays within.
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        bounds(&self.env)
    }

    /// Starts an episode drawn from `seed` (the env's own random stream, reseeded).
    fn reset(&mut self, seed: u64) -> Vec<f64> {
        self.env.reseed(seed);
        self.env.reset();
        observation(&self.env)
    }

    /// Starts the next episode of the env's stream, unseeded.
    fn reset_unseeded(&mut self) -> Vec<f64> {
        self.env.reset();
        observation(&self.env)
    }

    /// (observation, reward, terminated, truncated); a finished episode goes into the
    /// metrics.
    fn step(&mut self, action: usize) -> PyResult<(Vec<f64>, f64, bool, bool)> {
        if action >= self.env.action_count() {
            return Err(PyValueError::new_err(format!(
                "action {action} is out of range: the actions are 0..{}",
                self.env.action_count()
            )));
        }
        let step = self.env.step(action);
        if step.done() {
            self.metrics.record(&self.env.episode());
        }
        Ok((observation(&self.env), step.reward, step.terminated, step.truncated))
    }

    /// The current episode's summary (what the dissertation's metrics are computed from).
    fn episode<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        summary(py, &self.env.episode())
    }

    /// The dissertation's metrics over the episodes finished since the last
    /// `clear_metrics`, as JSON (the keys of `launcher eval --json`).
    fn metrics_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.metrics.report()).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// Forgets the finished episodes.
    fn clear_metrics(&mut self) {
        self.metrics = Metrics::for_env(&self.env);
    }

    /// MountainCar's (position, velocity), exact.
    #[getter]
    fn get_state(&self) -> PyResult<(f64, f64)> {
        match &self.env {
            AnyEnv::MountainCar(_) => {
                let o = observation(&self.env);
                Ok((o[0], o[1]))
            }
            AnyEnv::TempReg(_) => Err(PyValueError::new_err("only MountainCar envs have a settable state")),
        }
    }

    /// Starts a new episode from MountainCar's (position, velocity).
    #[setter]
    fn set_state(&mut self, state: (f64, f64)) -> PyResult<()> {
        match &mut self.env {
            AnyEnv::MountainCar(car) => car.reset_to(state.0, state.1).map_err(PyValueError::new_err),
            AnyEnv::TempReg(_) => Err(PyValueError::new_err("only MountainCar envs have a settable state")),
        }
    }
}

/// What a vector step gives back: observations row by row, rewards, terminated, truncated.
type VectorStep = (Vec<f64>, Vec<f64>, Vec<bool>, Vec<bool>);

/// `n` copies of one environment stepped together, reset as Gymnasium 1.x's vector envs
/// do by default (next step): the step after an episode ends resets that copy, ignores its
/// action and reports reward 0, neither terminated nor truncated.
#[pyclass(module = "rlshape_envs._native")]
struct NativeVectorEnv {
    envs: Vec<AnyEnv>,
    ended: Vec<bool>,
    observations: Vec<f64>,
}

#[pymethods]
impl NativeVectorEnv {
    #[new]
    fn new(env_id: &str, scenario: &str, copies: usize) -> PyResult<Self> {
        if !(1..=65_536).contains(&copies) {
            return Err(PyValueError::new_err(format!("{copies} copies; 1 to 65536 are allowed")));
        }
        let spec = spec(env_id, scenario)?;
        let envs: Vec<AnyEnv> = (0..copies).map(|k| spec.build(k as u64)).collect();
        let width = envs[0].observation_len();
        Ok(Self { ended: vec![false; copies], observations: vec![0.0; copies * width], envs })
    }

    /// Copy `k` starts from `seed + k`; the observations, row by row.
    fn reset(&mut self, seed: u64) -> Vec<f64> {
        for (k, env) in self.envs.iter_mut().enumerate() {
            env.reseed(seed.wrapping_add(k as u64));
            env.reset();
        }
        self.ended.fill(false);
        self.observe()
    }

    /// (observations row by row, rewards, terminated, truncated).
    fn step(&mut self, actions: Vec<usize>) -> PyResult<VectorStep> {
        if actions.len() != self.envs.len() {
            return Err(PyValueError::new_err(format!(
                "{} actions for {} copies",
                actions.len(),
                self.envs.len()
            )));
        }
        let count = self.envs[0].action_count();
        if let Some(bad) = actions.iter().find(|&&a| a >= count) {
            return Err(PyValueError::new_err(format!(
                "action {bad} is out of range: the actions are 0..{count}"
            )));
        }
        let n = self.envs.len();
        let (mut rewards, mut terminated, mut truncated) = (vec![0.0; n], vec![false; n], vec![false; n]);
        for (k, (env, &action)) in self.envs.iter_mut().zip(&actions).enumerate() {
            if self.ended[k] {
                env.reset();
                self.ended[k] = false;
                continue;
            }
            let step = env.step(action);
            (rewards[k], terminated[k], truncated[k]) = (step.reward, step.terminated, step.truncated);
            self.ended[k] = step.done();
        }
        Ok((self.observe(), rewards, terminated, truncated))
    }

    /// Values per observation.
    #[getter]
    fn observation_len(&self) -> usize {
        self.envs[0].observation_len()
    }
}

impl NativeVectorEnv {
    fn observe(&mut self) -> Vec<f64> {
        let width = self.envs[0].observation_len();
        for (env, row) in self.envs.iter().zip(self.observations.chunks_mut(width)) {
            env.observe_exact(row);
        }
        self.observations.clone()
    }
}

/// Every env id and its scenarios.
#[pyfunction]
fn env_ids() -> Vec<(&'static str, Vec<&'static str>)> {
    EnvId::ALL.iter().map(|id| (id.name(), id.scenario_names())).collect()
}

#[pymodule]
fn _native(module: &Bound<'_, PyModule>) -> PyResult<()> {
    module.add_class::<NativeEnv>()?;
    module.add_class::<NativeVectorEnv>()?;
    module.add_function(wrap_pyfunction!(env_ids, module)?)?;
    Ok(())
}
