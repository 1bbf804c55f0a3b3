//! `boidspe._core`: what the Python environments (`python/boidspe`) need from Rust. The external
//! brain of `boidspe_policy::external` (its ports, the actor's observation and action mapping), and
//! the scenario checks of `boidspe_shared::scenario`, so that a Python run reads the scenario
//! exactly as `orchestrator up` does.
//!
//! The brain waits for frames with the interpreter released; between slices of a wait it takes
//! the interpreter back to let Python's signal handlers run (Ctrl-C) and to call the caller's
//! check (is the orchestrator alive).

use std::path::{Path, PathBuf};
use std::time::Duration;

use boidspe_policy::external::{ExternalBrain, ExternalError, FrameOut, external_agents};
use boidspe_shared::bus::{domain_files, domain_prefix};
use boidspe_shared::limits::MAX_ARENAS;
use boidspe_shared::messages::{Outcome, truncated};
use boidspe_shared::rng::derive_seed;
use boidspe_shared::scenario::{ActionSpace, Scenario};
use iceoryx2::prelude::ipc_threadsafe;
use pyo3::buffer::PyBuffer;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

pyo3::create_exception!(_core, RunStopped, PyRuntimeError, "The run stopped: its orchestrator ended it.");

/// The most episodes a scenario's run may hold (`[run] episodes`): a Python run plays until it is
/// closed.
const UNBOUNDED_EPISODES: u32 = 10_000_000;

/// Python's error for an external brain's: bad actions are the caller's (ValueError).
struct BrainError(PyErr);

impl From<ExternalError> for BrainError {
    fn from(e: ExternalError) -> Self {
        BrainError(match e {
            ExternalError::Stopped => RunStopped::new_err(e.to_string()),
            ExternalError::Shape { .. } | ExternalError::NonFinite { .. } | ExternalError::NoFrame => {
                PyValueError::new_err(e.to_string())
            }
            e => PyRuntimeError::new_err(e.to_string()),
        })
    }
}

impl From<PyErr> for BrainError {
    fn from(e: PyErr) -> Self {
        BrainError(e)
    }
}

impl From<BrainError> for PyErr {
    fn from(e: BrainError) -> Self {
        e.0
    }
}

/// Asks Python, with the interpreter taken back, whether to go on waiting: its signal handlers
/// (a Ctrl-C raises KeyboardInterrupt here) and then `check`.
fn ask(check: &Py<PyAny>) -> Result<(), BrainError> {
    Python::attach(|py| {
        py.check_signals()?;
        check.call0(py)?;
        Ok(())
    })
}

/// The scenario at `path` as a Python run plays it: validated as `orchestrator up` validates it,
/// with `arenas` arenas and `seed` where given, and an episode budget it does not reach. Returns
/// the resolved TOML to start the run with. ValueError names the file, line and key of bad input.
#[pyfunction]
#[pyo3(signature = (path, arenas=None, seed=None))]
fn prepare(path: PathBuf, arenas: Option<u32>, seed: Option<u64>) -> PyResult<String> {
    let mut s = Scenario::load(&path).map_err(|e| PyValueError::new_err(e.to_string()))?;
    if s.external_agents().is_empty() {
        return Err(PyValueError::new_err(format!(
            "{}: no team has brain = \"external\": nothing for Python to drive",
            path.display()
        )));
    }
    if let Some(n) = arenas {
        if !(1..=MAX_ARENAS).contains(&n) {
            return Err(PyValueError::new_err(format!("num_envs = {n}: 1 to {MAX_ARENAS} arenas")));
        }
        s.arena.count = n;
    }
    if let Some(seed) = seed {
        s.seed = seed;
    }
    s.run.episodes = UNBOUNDED_EPISODES;
    let text = s.to_toml();
    // What the orchestrator will read: the changes must leave a valid scenario.
    Scenario::parse(&text, &path).map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(text)
}

/// What a scenario's external brain drives, before any run starts: a dict of `arenas`,
/// `obs_dim`, `action_dim`, `action` (the action's form), `agents` (name, UAV index, role),
/// `control_hz` and `max_episode_steps`.
#[pyfunction]
#[pyo3(signature = (path, arenas=None))]
fn describe<'py>(py: Python<'py>, path: PathBuf, arenas: Option<u32>) -> PyResult<Bound<'py, PyDict>> {
    let text = prepare(path.clone(), arenas, None)?;
    let s = Scenario::parse(&text, &path).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let layout = boidspe_shared::actor::ActorLayout::of_scenario(&s);
    let d = PyDict::new(py);
    d.set_item("name", &s.name)?;
    d.set_item("seed", s.seed)?;
    d.set_item("arenas", s.arena.count)?;
    d.set_item("obs_dim", layout.obs_dim)?;
    d.set_item("action_dim", layout.action_dim)?;
    d.set_item(
        "action",
        match s.learner.action {
            ActionSpace::Velocity => "velocity",
            ActionSpace::Paper => "paper",
        },
    )?;
    let agents: Vec<(String, u32, &str)> =
        external_agents(&s).iter().map(|a| (a.name(), a.uav, a.role.name())).collect();
    d.set_item("agents", agents)?;
    d.set_item("control_hz", s.physics.control_hz)?;
    d.set_item("max_episode_steps", s.episode_max_ticks())?;
    Ok(d)
}

/// Seed `index` of the stream of seeds derived from `base` (the runs that unseeded resets start).
#[pyfunction(name = "derive_seed")]
fn derived_seed(base: u64, index: u64) -> u64 {
    derive_seed(base, index)
}

/// The files in shared memory of run `run_id`'s iceoryx2 domain (none once it is cleaned up).
#[pyfunction]
fn shared_memory_files(run_id: &str) -> Vec<PathBuf> {
    domain_files(&domain_prefix(run_id))
}

/// The outcome's name of an episode end (`capture`, `timeout`, …), and whether it was truncated.
#[pyfunction]
fn outcome(code: u32) -> PyResult<(&'static str, bool)> {
    let o = Outcome::from_u32(code).ok_or_else(|| PyValueError::new_err(format!("no outcome {code}")))?;
    Ok((o.as_str(), truncated(code)))
}

/// One frame as the brain read it, before it goes into the caller's arrays.
#[derive(Default)]
struct Scratch {
    obs: Vec<f32>,
    reward: Vec<f32>,
    ended: Vec<u32>,
    final_obs: Vec<f32>,
    episode: Vec<u32>,
    /// The actions of a step, read out of the caller's array.
    actions: Vec<f32>,
}

/// The external brain of a run that this process started (see `boidspe.run`).
#[pyclass(module = "boidspe._core")]
struct Brain {
    inner: Option<ExternalBrain<ipc_threadsafe::Service>>,
    scratch: Scratch,
}

impl Brain {
    fn brain(&mut self) -> PyResult<&mut ExternalBrain<ipc_threadsafe::Service>> {
        self.inner.as_mut().ok_or_else(|| PyRuntimeError::new_err("the brain is closed"))
    }
}

fn writable<T: pyo3::buffer::Element>(array: &Bound<'_, PyAny>, what: &str, len: usize) -> PyResult<PyBuffer<T>> {
    let buffer = PyBuffer::<T>::get(array)?;
    if buffer.readonly() || !buffer.is_c_contiguous() || buffer.item_count() != len {
        return Err(PyValueError::new_err(format!("{what}: a writable C-contiguous array of {len} items")));
    }
    Ok(buffer)
}

#[pymethods]
impl Brain {
    /// Joins run `run_id` (directory `run_dir`) that an orchestrator is bringing up, waiting up to
    /// `timeout_s`; `check` is called between looks and raises to give up.
    #[staticmethod]
    fn attach(py: Python<'_>, run_id: String, run_dir: PathBuf, timeout_s: f64, check: Py<PyAny>) -> PyResult<Self> {
        let timeout = Duration::from_secs_f64(timeout_s.max(0.0));
        let inner = py.detach(|| {
            ExternalBrain::<ipc_threadsafe::Service>::attach(&run_id, Path::new(&run_dir), timeout, || ask(&check))
        })?;
        let (a, k, d) = (inner.arenas(), inner.agents().len(), inner.obs_dim());
        let scratch = Scratch {
            obs: vec![0.0; a * k * d],
            reward: vec![0.0; a * k],
            ended: vec![0; a],
            final_obs: vec![0.0; a * k * d],
            episode: vec![0; a],
            actions: vec![0.0; a * k * inner.action_dim()],
        };
        Ok(Self { inner: Some(inner), scratch })
    }

    /// Waits for the next frame and writes it into the arrays (float32 `obs` and `final_obs` of
    /// arenas × agents × obs_dim, float32 `reward` of arenas × agents, uint32 `ended` and
    /// `episode` of arenas); returns its tick. `final_obs` rows are written for ended arenas only.
    #[allow(clippy::too_many_arguments)]
    fn next_frame(
        &mut self,
        py: Python<'_>,
        obs: &Bound<'_, PyAny>,
        reward: &Bound<'_, PyAny>,
        ended: &Bound<'_, PyAny>,
        final_obs: &Bound<'_, PyAny>,
        episode: &Bound<'_, PyAny>,
        check: Py<PyAny>,
    ) -> PyResult<u64> {
        let Scratch { obs: o, reward: r, ended: e, final_obs: f, episode: ep, .. } = &mut self.scratch;
        let buffers = (
            writable::<f32>(obs, "obs", o.len())?,
            writable::<f32>(reward, "reward", r.len())?,
            writable::<u32>(ended, "ended", e.len())?,
            writable::<f32>(final_obs, "final_obs", f.len())?,
            writable::<u32>(episode, "episode", ep.len())?,
        );
        let brain = self.inner.as_mut().ok_or_else(|| PyRuntimeError::new_err("the brain is closed"))?;
        let tick = py.detach(|| {
            let mut out = FrameOut { obs: o, reward: r, ended: e, final_obs: f, episode: ep };
            brain.next_frame(&mut out, || ask(&check))
        })?;
        buffers.0.copy_from_slice(py, o)?;
        buffers.1.copy_from_slice(py, r)?;
        buffers.2.copy_from_slice(py, e)?;
        buffers.3.copy_from_slice(py, f)?;
        buffers.4.copy_from_slice(py, ep)?;
        Ok(tick)
    }

    /// Publishes the actions (float32, arenas × agents × action_dim) of the frame last read.
    fn act(&mut self, py: Python<'_>, actions: &Bound<'_, PyAny>) -> PyResult<()> {
        let buffer = PyBuffer::<f32>::get(actions)?;
        let brain = self.inner.as_mut().ok_or_else(|| PyRuntimeError::new_err("the brain is closed"))?;
        let result = if buffer.item_count() == self.scratch.actions.len() {
            buffer.copy_to_slice(py, &mut self.scratch.actions)?;
            brain.act(&self.scratch.actions)
        } else {
            // The brain names the wrong length.
            brain.act(&buffer.to_vec(py)?)
        };
        result.map_err(|e| BrainError::from(e).into())
    }

    /// The run's resolved scenario, as TOML.
    fn scenario(&mut self) -> PyResult<String> {
        Ok(self.brain()?.scenario().to_toml())
    }

    /// Leaves the run: its ports and its node go (the run's orchestrator is stopped by the caller).
    fn close(&mut self) {
        self.inner = None;
    }

    #[getter]
    fn closed(&self) -> bool {
        self.inner.is_none()
    }
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // A run that fails under this process is cleaned up by its orchestrator while the brain's
    // node is still attached; iceoryx2's warnings about the files gone would only be noise.
    iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error);
    m.add_class::<Brain>()?;
    m.add("RunStopped", m.py().get_type::<RunStopped>())?;
    // Where the checkout this module was built from builds its binaries.
    m.add("BUILT_ORCHESTRATOR", concat!(env!("CARGO_MANIFEST_DIR"), "/../target/release/orchestrator"))?;
    m.add_function(wrap_pyfunction!(prepare, m)?)?;
    m.add_function(wrap_pyfunction!(describe, m)?)?;
    m.add_function(wrap_pyfunction!(derived_seed, m)?)?;
    m.add_function(wrap_pyfunction!(shared_memory_files, m)?)?;
    m.add_function(wrap_pyfunction!(outcome, m)?)?;
    Ok(())
}
