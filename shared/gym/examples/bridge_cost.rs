//! What the bridge costs per step: `cargo run --release -p lnt-gym --example bridge_cost -- [ID]
//! [STEPS] [HOOKS.py]` steps a Gymnasium env through [`lnt_gym::GymTask`] and, alternately, in
//! a plain Python loop of `env.step` in the same embedded interpreter, and prints steps/s of each.

use lnt_envs::env::Env;
use lnt_gym::{GymSpec, GymTask};
use pyo3::prelude::*;
use std::ffi::CString;
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let id = args.next().unwrap_or_else(|| "Pusher-v5".into());
    let steps: usize = args
        .next()
        .map_or(5000, |s| s.parse().expect("STEPS is a number"));
    let hooks = args.next();
    let spec = GymSpec::parse(&format!("gym:{id}"), hooks.as_deref(), false).expect("a gym name");
    let mut task = GymTask::new(&spec).unwrap_or_else(|e| panic!("{e}"));
    let act = task.action_space().size();
    let plain = CString::new(format!(
        "import gymnasium as gym, numpy as np, time\nenv = gym.make('{id}')\nenv.reset(seed=0)\na = np.zeros({act})\ndef run(n):\n    t = time.perf_counter()\n    for _ in range(n):\n        _, _, te, tr, _ = env.step(a)\n        if te or tr:\n            env.reset()\n    return n / (time.perf_counter() - t)\n"
    ))
    .expect("no NUL");
    let plain =
        Python::attach(|py| PyModule::from_code(py, &plain, c"plain.py", c"plain").map(|m| m.unbind()))
            .unwrap_or_else(|e| panic!("{e}"));
    task.reset(Some(0));
    let zeros = vec![0.0f32; act];
    let (mut bridge, mut python) = (Vec::new(), Vec::new());
    for _ in 0..3 {
        let t = Instant::now();
        for _ in 0..steps {
            let s = task.step(&zeros);
            if s.terminated || s.truncated {
                task.reset(None);
            }
        }
        bridge.push(steps as f64 / t.elapsed().as_secs_f64());
        let rate: f64 = Python::attach(|py| plain.bind(py).getattr("run")?.call1((steps,))?.extract())
            .unwrap_or_else(|e: PyErr| panic!("{e}"));
        python.push(rate);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (b, p) = (median(&mut bridge), median(&mut python));
    println!(
        "{{\"env\":\"{id}\",\"steps\":{steps},\"bridge_steps_per_s\":{b:.0},\"python_steps_per_s\":{p:.0},\"bridge_us\":{:.1},\"python_us\":{:.1}}}",
        1e6 / b,
        1e6 / p
    );
}
