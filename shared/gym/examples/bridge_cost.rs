//! What the bridge costs per step: `cargo run --release -p lnt-gym --example bridge_cost -- [ID]
//! [STEPS] [HOOKS.py]` steps a Gymnasium env three ways, alternated, and prints µs a step of
//! each (medians of 5 rounds):
//! - `bridge_us`: [`lnt_gym::GymTask::step`] from Rust, everything a step of an actor pays;
//! - `python_side_us`: the bridge's Python half (`Bridge.step`, hooks included) in a Python loop;
//! - `env_us`: `env.step` of the same env (its TimeLimit off, as under lnt) in a Python loop.
//!
//! `bridge_us - env_us` is what the bridge adds to the env's own step; `bridge_us -
//! python_side_us` is the crossing from Rust and back. Times are the thread's CPU time
//! (`time.thread_time`), so another process on the machine changes them little.

use lnt_envs::env::Env;
use lnt_gym::{GymSpec, GymTask};
use pyo3::prelude::*;

const LOOPS: &std::ffi::CStr = c"
import time
import numpy as np
def clock():
    return time.thread_time()
def bridge_loop(bridge, n):
    a = np.zeros(bridge.low.shape[0]).tobytes()
    t = time.thread_time()
    for _ in range(n):
        bridge.step(a)
    return (time.thread_time() - t) / n
def env_loop(bridge, n):
    a = np.zeros(bridge.low.shape[0])
    t = time.thread_time()
    for _ in range(n):
        bridge.env.step(a)
    return (time.thread_time() - t) / n
";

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
    let clock = || -> f64 {
        Python::attach(|py| loops.bind(py).getattr("clock")?.call0()?.extract::<f64>())
            .unwrap_or_else(|e: PyErr| panic!("{e}"))
    };
    let python = |name: &str, task: &GymTask| -> f64 {
        Python::attach(|py| {
            let f = loops.bind(py).getattr(name)?;
            f.call1((task.python_side().bind(py), steps))?.extract::<f64>()
        })
        .unwrap_or_else(|e: PyErr| panic!("{e}"))
    };
    let zeros = vec![0.0f32; task.action_space().size()];
    let (mut bridge, mut inside, mut env) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..5 {
        task.reset(Some(0));
        let t = clock();
        for _ in 0..steps {
            task.step(&zeros);
        }
        bridge.push((clock() - t) / steps as f64);
        task.reset(Some(0));
        inside.push(python("bridge_loop", &task));
        task.reset(Some(0));
        env.push(python("env_loop", &task));
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2] * 1e6
    };
    let (b, i, e) = (median(&mut bridge), median(&mut inside), median(&mut env));
    println!(
        "{{\"env\":\"{id}\",\"steps\":{steps},\"bridge_us\":{b:.1},\"python_side_us\":{i:.1},\"env_us\":{e:.1},\"added_us\":{:.1}}}",
        b - e
    );
}
