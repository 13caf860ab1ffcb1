//! `lnt-gym`: a Gymnasium environment as an lnt task, stepped from Python inside this process.
//!
//! The interpreter is embedded (PyO3): it is the libpython this binary links, and the packages
//! come from the user's virtual environment ([`GymSpec::venv`]), whose `site-packages` is added
//! to its path. The Python side
//! (`bridge.py`, compiled into the binary) holds the env and the user's Leave No Trace hooks and
//! does one call per step, so lnt crosses into Python once per env step (see
//! `docs/design/gymnasium.md`).
//!
//! A [`GymTask`] is an [`Env`] whose observations and actions are `Vec<f32>`, actions in
//! [-1, 1]^d mapped onto the env's action box (here, in Rust: numpy's small-array overhead made
//! the map a third of the bridge's cost in Python). A failure in Python while stepping (the user's hook
//! raised, the env broke) cannot be returned through [`Env::step`]: the step reports a broken
//! state (`needs_hard_reset`), and the error waits in [`GymTask::take_failure`].

use lnt_envs::env::{Env, GroundTruth, Reset, Space, Step};
use lnt_envs::scene::Scene;
use lnt_envs::task::Task;
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use std::ffi::CString;
use std::path::{Path, PathBuf};

/// The Python side, compiled in.
const BRIDGE: &str = include_str!("bridge.py");

/// Why a Gymnasium env cannot be made or stepped; the message is Python's, with what lnt was
/// doing.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct GymError(pub String);

/// Which env, and the user's hooks.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GymSpec {
    /// A Gymnasium id (`Pusher-v5`), or `module:callable` for a user's constructor (a module
    /// name or a `.py` path before the last colon).
    pub target: String,
    /// The hooks module (a `.py` path or a module name), if any.
    pub hooks: Option<String>,
    /// Whether the run needs `reset_reward` (Leave No Trace does; the status quo does not).
    pub needs_reset_reward: bool,
    /// The virtual environment whose packages the interpreter uses: `LNT_GYM_VENV`, else an
    /// activated `VIRTUAL_ENV`, else the `.venv-gym` of the checkout the binary was built in,
    /// else none (the interpreter's own packages).
    pub venv: Option<PathBuf>,
}

impl GymSpec {
    /// The spec of an lnt env name `gym:TARGET`, or `None` if the name is not a Gymnasium one.
    pub fn parse(name: &str, hooks: Option<&str>, needs_reset_reward: bool) -> Option<Self> {
        let target = name.strip_prefix("gym:")?;
        Some(GymSpec {
            target: target.to_string(),
            hooks: hooks.map(str::to_string),
            needs_reset_reward,
            venv: std::env::var_os("LNT_GYM_VENV")
                .or_else(|| std::env::var_os("VIRTUAL_ENV"))
                .map(PathBuf::from)
                .or_else(checkout_venv),
        })
    }
}

/// The `.venv-gym` (made by `deploy/gym-venv`) of the checkout this binary was built in: the
/// first folder above the executable that holds one (`target/release/lnt-actor` is three
/// levels below it, a test binary in `target/release/deps/` four).
fn checkout_venv() -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    exe.ancestors()
        .skip(1)
        .take(6)
        .map(|dir| dir.join(".venv-gym"))
        .find(|venv| venv.join("bin/python").exists())
}

/// Adds a virtual environment's packages to the embedded interpreter's path.
fn add_venv(py: Python<'_>, venv: &Path) -> PyResult<()> {
    let code = c"
import os, site, sys
def add(venv):
    lib = os.path.join(venv, 'lib')
    want = 'python%d.%d' % sys.version_info[:2]
    found = sorted(d for d in os.listdir(lib) if d.startswith('python')) if os.path.isdir(lib) else []
    if want not in found:
        raise RuntimeError('the virtual environment %s has %s, this lnt embeds %s: make the venv with that Python' % (venv, found or 'no Python', want))
    site.addsitedir(os.path.join(lib, want, 'site-packages'))
";
    let m = PyModule::from_code(py, code, c"lnt_venv.py", c"lnt_venv")?;
    m.getattr("add")?.call1((venv.to_string_lossy().into_owned(),))?;
    Ok(())
}

fn error(py: Python<'_>, doing: &str, e: PyErr) -> GymError {
    let detail = e.value(py).to_string();
    let kind = e
        .get_type(py)
        .name()
        .map_or_else(|_| "error".into(), |n| n.to_string());
    let packages = ["gymnasium", "numpy", "mujoco"];
    let missing_package = packages
        .iter()
        .any(|p| detail.contains(&format!("No module named '{p}")));
    let hint = if kind == "ModuleNotFoundError" && missing_package {
        " (install the Python side with `deploy/gym-venv DIR` and name it with LNT_GYM_VENV=DIR, or activate the venv)"
    } else {
        ""
    };
    GymError(format!("{doing}: {kind}: {detail}{hint}"))
}

/// A Gymnasium env under lnt's [`Env`] contract.
pub struct GymTask {
    bridge: Py<PyAny>,
    /// `bridge.step`, looked up once.
    step_fn: Py<PyAny>,
    name: String,
    observation: Space,
    action: Space,
    episode_steps: usize,
    own_episode_steps: usize,
    control_dt: f32,
    /// The action box's centre and half-width per dimension.
    action_map: Vec<(f64, f64)>,
    action_bytes: Vec<u8>,
    last_obs: Vec<f32>,
    failure: Option<GymError>,
}

/// Floats from little-endian bytes.
fn floats(bytes: &[u8]) -> Vec<f32> {
    bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

impl GymTask {
    /// Makes the env of `spec`, checking its spaces and the hooks it needs.
    pub fn new(spec: &GymSpec) -> Result<Self, GymError> {
        Python::attach(|py| {
            if let Some(venv) = &spec.venv {
                add_venv(py, venv).map_err(|e| error(py, "cannot use the virtual environment", e))?;
            }
            let code = CString::new(BRIDGE).expect("the bridge has no NUL byte");
            let module = PyModule::from_code(py, &code, c"lnt_gym_bridge.py", c"lnt_gym_bridge")
                .map_err(|e| error(py, "cannot load lnt's Gymnasium bridge", e))?;
            let doing = format!("cannot make the Gymnasium env '{}'", spec.target);
            let bridge = module
                .getattr("Bridge")
                .and_then(|b| {
                    b.call1((
                        spec.target.as_str(),
                        spec.hooks.as_deref(),
                        spec.needs_reset_reward,
                    ))
                })
                .map_err(|e| error(py, &doing, e))?;
            let (obs, act, steps, dt): (usize, usize, usize, f64) = bridge
                .call_method0("shape")
                .and_then(|s| s.extract())
                .map_err(|e| error(py, &doing, e))?;
            let (low, high): (Vec<f64>, Vec<f64>) = bridge
                .call_method0("bounds")
                .and_then(|s| s.extract())
                .map_err(|e| error(py, &doing, e))?;
            let action_map = low
                .iter()
                .zip(&high)
                .map(|(l, h)| ((h + l) / 2.0, (h - l) / 2.0))
                .collect();
            Ok(GymTask {
                step_fn: bridge.getattr("step").map_err(|e| error(py, &doing, e))?.unbind(),
                bridge: bridge.unbind(),
                name: format!("gym:{}", spec.target),
                observation: Space::uniform_box(obs, f32::NEG_INFINITY, f32::INFINITY),
                action: Space::uniform_box(act, -1.0, 1.0),
                episode_steps: steps,
                own_episode_steps: steps,
                control_dt: dt as f32,
                action_map,
                action_bytes: Vec::with_capacity(8 * act),
                last_obs: vec![0.0; obs],
                failure: None,
            })
        })
    }

    /// The env's own episode length (its TimeLimit's, taken off), 0 if it has none.
    pub fn own_episode_steps(&self) -> usize {
        self.own_episode_steps
    }

    /// Sets lnt's episode length T (the env's own by default).
    pub fn set_episode_steps(&mut self, steps: usize) {
        self.episode_steps = steps;
    }

    /// The Python side (`bridge.py`'s `Bridge`), for measurements that call it from Python.
    pub fn python_side(&self) -> &Py<PyAny> {
        &self.bridge
    }

    /// A broken step: the state stays, the env must be reset, the error is kept.
    fn broken(&mut self, e: GymError) -> Step<Vec<f32>> {
        self.failure.get_or_insert(e);
        Step {
            obs: self.last_obs.clone(),
            reward_forward: 0.0,
            reward_reset: 0.0,
            terminated: false,
            truncated: true,
            truth: GroundTruth {
                irreversible: false,
                needs_hard_reset: true,
            },
        }
    }
}

impl Env for GymTask {
    type Obs = Vec<f32>;
    type Action = Vec<f32>;

    fn observation_space(&self) -> &Space {
        &self.observation
    }

    fn action_space(&self) -> &Space {
        &self.action
    }

    fn reset(&mut self, seed: Option<u64>) -> Reset<Vec<f32>> {
        let out = Python::attach(|py| -> Result<(Vec<f32>, f32, bool), GymError> {
            let r = self.bridge.bind(py).call_method1("reset", (seed,));
            r.and_then(|r| {
                let (obs, rr, irr): (Bound<'_, PyBytes>, f32, bool) = r.extract()?;
                Ok((floats(obs.as_bytes()), rr, irr))
            })
            .map_err(|e| error(py, "the Gymnasium env's reset failed", e))
        });
        match out {
            Ok((obs, reward_reset, irreversible)) => {
                self.last_obs = obs;
                Reset {
                    obs: self.last_obs.clone(),
                    reward_reset,
                    truth: GroundTruth {
                        irreversible,
                        needs_hard_reset: false,
                    },
                }
            }
            Err(e) => {
                self.failure.get_or_insert(e);
                Reset {
                    obs: self.last_obs.clone(),
                    reward_reset: 0.0,
                    truth: GroundTruth::default(),
                }
            }
        }
    }

    fn step(&mut self, action: &Vec<f32>) -> Step<Vec<f32>> {
        self.action_bytes.clear();
        let mapped = action
            .iter()
            .zip(&self.action_map)
            .map(|(a, (centre, half))| centre + half * f64::from(a.clamp(-1.0, 1.0)));
        self.action_bytes.extend(mapped.flat_map(f64::to_le_bytes));
        type Out = (Vec<f32>, f32, f32, bool, bool, bool);
        let out = Python::attach(|py| -> Result<Out, GymError> {
            let bytes = PyBytes::new(py, &self.action_bytes);
            let r = self.step_fn.bind(py).call1((bytes,));
            // The observation is read straight from Python's bytes (a Vec<u8> extraction
            // would go through the sequence protocol, one byte at a time).
            r.and_then(|r| {
                let (obs, rf, rr, te, tr, irr): (Bound<'_, PyBytes>, f32, f32, bool, bool, bool) =
                    r.extract()?;
                Ok((floats(obs.as_bytes()), rf, rr, te, tr, irr))
            })
            .map_err(|e| error(py, "the Gymnasium env's step failed", e))
        });
        match out {
            Ok((obs, reward_forward, reward_reset, terminated, truncated, irreversible)) => {
                self.last_obs = obs;
                Step {
                    obs: self.last_obs.clone(),
                    reward_forward,
                    reward_reset,
                    terminated,
                    truncated,
                    truth: GroundTruth {
                        irreversible,
                        needs_hard_reset: false,
                    },
                }
            }
            Err(e) => self.broken(e),
        }
    }
}

/// lnt's episode length and the failure slot; a Gymnasium env has no picture lnt can draw.
impl Task for GymTask {
    fn name(&self) -> &str {
        &self.name
    }

    fn episode_steps(&self) -> usize {
        self.episode_steps
    }

    /// The env's `dt`, 0 if it does not say.
    fn control_dt(&self) -> f32 {
        self.control_dt
    }

    fn scene(&self) -> Option<Scene> {
        None
    }

    fn take_failure(&mut self) -> Option<String> {
        self.failure.take().map(|e| e.0)
    }
}

#[cfg(test)]
mod tests;
