//! What the bridge costs per step: `cargo run --release -p lnt-gym --example bridge_cost -- [ID]
//! [STEPS] [HOOKS.py]` prints one JSON line of µs a step (thread CPU time, medians of 5
//! alternated rounds of STEPS steps each):
//! - `env_us`: the env's own `env.step`, in a Python loop (its TimeLimit off, as under lnt);
//! - `hooks_us`: the user's hooks (`reset_reward`, `irreversible`, `forward_reward`) on one of
//!   the env's observations, in a Python loop;
//! - `bridge_us`: what running the env from Rust adds (the crossing, the conversions, the
//!   checks): [`lnt_gym::GymTask::step`] from Rust with the env replaced by one that returns a
//!   stored observation and no hooks, less that stand-in's own step in a Python loop;
//! - `step_us`: the whole step through the bridge, the real env and hooks;
//! - `policy_us`, `abort_check_us`: the rest of an actor's forward step, the forward policy
//!   (400/300) and the abort check (the quick preset's 5 reset critics, int8, one thread) on the
//!   env's sizes.
//!
//! `bridge_share` is `bridge_us` over an actor's forward step (`env_us` + `hooks_us` +
//! `bridge_us` + `policy_us` + `abort_check_us`), `bridge_share_no_check` over a step without
//! the abort check (a reset step). Measured apart, the parts do not carry the env's
//! step-to-step variation into the bridge's small figure. Times are the thread's CPU time, so
//! another process on the machine changes them little.

use lnt_controller::AbortRule;
use lnt_envs::env::Env;
use lnt_gym::{GymSpec, GymTask};
use lnt_nn::layout::{AgentLayout, NetDims};
use lnt_nn::{PolicyNet, QEnsemble};
use pyo3::prelude::*;

const LOOPS: &std::ffi::CStr = c"
import time
import numpy as np
clock = time.thread_time
class StoredObservation:
    # Returns one stored observation of the real env: the bridge's work without the env's.
    def __init__(self, env, obs):
        self.inner, self.obs = env, obs
    def step(self, action):
        return self.obs, 0.0, False, False, {}
    def __getattr__(self, name):
        return getattr(self.inner, name)
HOOKS = ('reset_reward', 'irreversible', 'forward_reward')
def stand_in(bridge, on, obs=None):
    # Swaps the real env and hooks out (on) or back in (off).
    if on:
        bridge.saved = (bridge.env, [getattr(bridge, h) for h in HOOKS])
        bridge.env = StoredObservation(bridge.env, obs)
        for h in HOOKS:
            setattr(bridge, h, None)
    else:
        bridge.env, hooks = bridge.saved
        for h, f in zip(HOOKS, hooks):
            setattr(bridge, h, f)
def stand_in_loop(bridge, obs, n):
    env, a = StoredObservation(None, obs), np.zeros(bridge.low.shape[0])
    t = clock()
    for _ in range(n):
        env.step(a)
    return (clock() - t) / n
def env_loop(bridge, n):
    a = np.zeros(bridge.low.shape[0])
    t = clock()
    for _ in range(n):
        bridge.env.step(a)
    return (clock() - t) / n
def hooks_loop(bridge, obs, n):
    a = np.zeros(bridge.low.shape[0])
    rr, irr, fr = (getattr(bridge, h) for h in HOOKS)
    t = clock()
    for _ in range(n):
        if rr is not None:
            rr(obs)
        if irr is not None:
            irr(obs)
        if fr is not None:
            fr(obs, a, 0.0)
    return (clock() - t) / n
def observation(bridge):
    obs, *_ = bridge.env.step(np.zeros(bridge.low.shape[0]))
    return obs
";

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2] * 1e6
}

fn main() {
    let mut args = std::env::args().skip(1);
    let id = args.next().unwrap_or_else(|| "Pusher-v5".into());
    let steps: usize = args
        .next()
        .map_or(5000, |s| s.parse().expect("STEPS is a number"));
    let hooks = args.next();
    let spec = GymSpec::parse(&format!("gym:{id}"), hooks.as_deref(), false).expect("a gym name");
    let mut task = GymTask::new(&spec).unwrap_or_else(|e| panic!("{e}"));
    let loops =
        Python::attach(|py| PyModule::from_code(py, LOOPS, c"loops.py", c"loops").map(|m| m.unbind()))
            .unwrap_or_else(|e| panic!("{e}"));
    let bridge = Python::attach(|py| task.python_side().clone_ref(py));
    task.reset(Some(0));
    let obs = Python::attach(|py| {
        loops
            .bind(py)
            .getattr("observation")?
            .call1((bridge.bind(py),))
            .map(|o| o.unbind())
    })
    .unwrap_or_else(|e| panic!("{e}"));
    // A Python function of the loops module, called with the bridge first.
    let python = |name: &str, with_obs: bool, n: Option<usize>| -> f64 {
        Python::attach(|py| -> PyResult<f64> {
            let f = loops.bind(py).getattr(name)?;
            let b = bridge.bind(py).clone().into_any();
            let o = obs.bind(py).clone();
            let r = match (with_obs, n) {
                (true, Some(n)) => f.call1((b, o, n))?,
                (false, Some(n)) => f.call1((b, n))?,
                (true, None) => f.call1((b, true, o))?,
                (false, None) => f.call1((b, false))?,
            };
            if n.is_some() { r.extract() } else { Ok(0.0) }
        })
        .unwrap_or_else(|e| panic!("{e}"))
    };
    let clock = || -> f64 {
        Python::attach(|py| loops.bind(py).getattr("clock")?.call0()?.extract::<f64>())
            .unwrap_or_else(|e: PyErr| panic!("{e}"))
    };
    let (n_obs, n_act) = (task.observation_space().size(), task.action_space().size());
    let layout = AgentLayout::new(NetDims::paper(n_obs, n_act), 5);
    let arena: Vec<f32> = (0..layout.len())
        .map(|i| ((i * 7919) % 1000) as f32 / 10_000.0 - 0.05)
        .collect();
    let mut policy = PolicyNet::new(&layout, &arena);
    let mut ensemble = QEnsemble::new(&layout, &arena);
    ensemble.set_parallel(false);

    let zeros = vec![0.0f32; n_act];
    let mut action = zeros.clone();
    let mut q = Vec::new();
    let per_step = |t: f64| (clock() - t) / steps as f64;
    let mut rounds: [Vec<f64>; 6] = Default::default();
    for _ in 0..5 {
        task.reset(Some(0));
        let t = clock();
        for _ in 0..steps {
            task.step(&zeros);
        }
        rounds[0].push(per_step(t));
        task.reset(Some(0));
        rounds[1].push(python("env_loop", false, Some(steps)));
        rounds[2].push(python("hooks_loop", true, Some(steps)));
        python("stand_in", true, None);
        let t = clock();
        for _ in 0..steps {
            task.step(&zeros);
        }
        let through = per_step(t);
        python("stand_in", false, None);
        rounds[3].push(through - python("stand_in_loop", true, Some(steps)));
        let o = task.step(&zeros).obs;
        let t = clock();
        for _ in 0..steps {
            policy.act(&o, &mut action);
        }
        rounds[4].push(per_step(t));
        let t = clock();
        for _ in 0..steps {
            ensemble.q_values_for_abort(&o, &action, AbortRule::Min, -1e3, &mut q);
        }
        rounds[5].push(per_step(t));
    }
    let [step, env, hooks_us, bridge_us, policy_us, abort] = rounds.map(median);
    let forward = env + hooks_us + bridge_us + policy_us + abort;
    println!(
        "{{\"env\":\"{id}\",\"steps\":{steps},\"step_us\":{step:.1},\"env_us\":{env:.1},\"hooks_us\":{hooks_us:.1},\"bridge_us\":{bridge_us:.1},\"policy_us\":{policy_us:.1},\"abort_check_us\":{abort:.1},\"bridge_share\":{:.3},\"bridge_share_no_check\":{:.3}}}",
        bridge_us / forward,
        bridge_us / (forward - abort)
    );
}
