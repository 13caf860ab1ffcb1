//! Gymnasium envs end to end: `deploy/lnt train --env gym:...` with actor processes that step
//! Gymnasium's Pusher-v5 from embedded Python, the evaluator on the same env, and bad input
//! refused by name. The Python side must be installed (`deploy/gym-venv`, which `.ci/run`
//! runs); `deploy/lnt` finds it in the repository's `.venv-gym`.

use lnt_tests::{
    assert_nothing_left, assert_trained, deploy, processes_of, refused, root, scratch, shm_files, stderr,
    stdout, summary, train_args,
};
use serde_json::Value;

const PUSHER_HOOKS: &str = "shared/gym/examples/pusher_resets.py";

/// A hooks file in `dir`.
fn hooks(dir: &std::path::Path, text: &str) -> String {
    let path = dir.join("hooks.py");
    std::fs::write(&path, text).unwrap();
    path.to_string_lossy().into_owned()
}

#[test]
fn lnt_trains_on_gymnasium_pusher_with_two_actor_processes() {
    let dir = scratch("gym-pusher");
    let d = dir.to_str().unwrap();
    let before = shm_files();
    let hooks = root().join(PUSHER_HOOKS);
    let h = hooks.to_str().unwrap();
    let extra = [
        "--env",
        "gym:Pusher-v5",
        "--gym-hooks",
        h,
        "--steps",
        "1500",
        "--actors",
        "2",
    ];
    let out = deploy(&train_args(d, &extra));
    let s = summary(&dir);
    assert_trained(&s, &out, 1500, 2);
    assert_eq!(
        (s["env"].as_str(), s["mode"].as_str()),
        (Some("gym:Pusher-v5"), Some("lnt")),
        "{s}"
    );
    // Pusher's episodes are 100 steps (its TimeLimit, taken over by lnt): Leave No Trace ran
    // forward and reset episodes, and hard resets only after failed resets.
    let config = std::fs::read_to_string(dir.join("config.toml")).unwrap();
    assert!(
        config.contains("forward_steps = 100") && config.contains("pusher_resets.py"),
        "{config}"
    );
    assert!(
        s["reset_steps"].as_u64().unwrap() > 0,
        "the reset policy acted: {s}"
    );
    assert_nothing_left(&dir, &before);

    let eval = deploy(&["eval", "--checkpoint", d, "--steps", "200"]);
    assert!(eval.status.success(), "{}", stderr(&eval));
    let line: Value = serde_json::from_str(stdout(&eval).trim()).unwrap();
    assert_eq!(line["steps"].as_u64(), Some(200));
    assert!((0.0..=1.0).contains(&line["reward_per_step"].as_f64().unwrap()));
}

#[test]
fn bad_gymnasium_input_is_refused_by_name_with_exit_code_2() {
    let dir = scratch("gym-bad");
    let run = dir.join("run");
    let r = run.to_str().unwrap();
    let range_only = hooks(&dir, "REWARD_RANGE = (0.0, 1.0)\n");
    let train = |extra: &[&str]| {
        let mut a = vec!["train", "--run-dir", r, "--steps", "300"];
        a.extend_from_slice(extra);
        deploy(&a)
    };
    let status_quo = ["--mode", "status-quo", "--gym-hooks", range_only.as_str()];
    refused(
        &train(&[&["--env", "gym:NoSuchEnv-v0"][..], &status_quo].concat()),
        &["NoSuchEnv"],
    );
    refused(
        &train(&[&["--env", "gym:CartPole-v1"][..], &status_quo].concat()),
        &["CartPole-v1", "Discrete", "Box"],
    );
    refused(
        &train(&["--env", "gym:Pusher-v5", "--gym-hooks", "/nonexistent/hooks.py"]),
        &["/nonexistent/hooks.py"],
    );
    refused(
        &train(&["--env", "gym:Pusher-v5", "--gym-hooks", "no_such_hooks_module"]),
        &["no_such_hooks_module"],
    );
    refused(
        &train(&["--env", "gym:Pusher-v5", "--gym-hooks", &range_only]),
        &["reset_reward"],
    );
    let out_of_range = hooks(
        &dir,
        "REWARD_RANGE = (-4.0, 0.0)\ndef reset_reward(obs):\n    return 1.5\n",
    );
    refused(
        &train(&["--env", "gym:Pusher-v5", "--gym-hooks", &out_of_range]),
        &["reset_reward returned 1.5", "[0, 1]"],
    );
    let raising = hooks(
        &dir,
        "REWARD_RANGE = (-4.0, 0.0)\ndef reset_reward(obs):\n    raise KeyError('no puck')\n",
    );
    refused(
        &train(&["--env", "gym:Pusher-v5", "--gym-hooks", &raising]),
        &["KeyError", "no puck"],
    );
    refused(
        &train(&["--env", "gym:no_such_file.py:make", "--gym-hooks", &range_only]),
        &["no_such_file.py"],
    );
    refused(
        &train(&["--env", "pusher", "--gym-hooks", &range_only]),
        &["gym_hooks", "Gymnasium"],
    );
    let png = dir.join("frames.png");
    let png = png.to_str().unwrap();
    refused(
        &deploy(&["render", "--env", "gym:Pusher-v5", "--steps", "10", "--out", png]),
        &["Gymnasium"],
    );
    assert!(
        !run.join("config.toml").exists(),
        "nothing was written for refused input"
    );
}

#[test]
fn a_hook_that_fails_mid_run_stops_the_run_with_exit_code_2() {
    let dir = scratch("gym-late");
    let run = dir.join("run");
    // The hook works for the checks before the run and the first steps, then raises.
    let late = hooks(
        &dir,
        "REWARD_RANGE = (-4.0, 0.0)\ncalls = [0]\ndef reset_reward(obs):\n    calls[0] += 1\n    if calls[0] > 300:\n        raise ValueError('the puck sensor broke')\n    return 0.5\n",
    );
    let out = deploy(&[
        "train",
        "--env",
        "gym:Pusher-v5",
        "--gym-hooks",
        &late,
        "--actors",
        "2",
        "--steps",
        "5000",
        "--run-dir",
        run.to_str().unwrap(),
    ]);
    refused(&out, &["the puck sensor broke"]);
    assert!(processes_of(&run).is_empty(), "{:?}", processes_of(&run));
}
