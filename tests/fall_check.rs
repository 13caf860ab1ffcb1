//! The fall check (`lnt.fall_check`) end to end: cliff cheetah started 1 m from the edge, so
//! that its robot falls into the pit within its first forward episodes and the fall critics have
//! falls to learn from (started nearer, at 0.3 m, the critics soon hold the start itself for lost
//! and do not judge); in process and with actor processes, its checkpoint resumed and evaluated,
//! and refused where no abort check runs; a check that refuses nothing leaves the run unchanged.

use lnt_tests::{
    bin, deploy, inline_run, inline_summary, refused, run, scratch, stderr, stdout, summary, train_args,
};
use serde_json::Value;

const NEAR_THE_EDGE: &[&str] = &["--env", "cliff_cheetah", "--set", "task.start_x=13.0"];
const FALL: &[&str] = &["--set", "lnt.fall_check=true", "--set", "lnt.reset_check=true"];

/// An in-process run of `steps` near the edge with `extra`, its summary without the timings.
fn inline_near_the_edge(tag: &str, steps: &str, extra: &[&str]) -> Value {
    inline_run_near_the_edge(tag, steps, extra).0
}

/// [`inline_near_the_edge`] and the run's directory.
fn inline_run_near_the_edge(tag: &str, steps: &str, extra: &[&str]) -> (Value, lnt_tests::Scratch) {
    let mut head = vec!["--steps", steps, "--seed", "3"];
    head.extend_from_slice(NEAR_THE_EDGE);
    inline_run(tag, &head, extra)
}

#[test]
fn a_fall_checked_run_repeats_refuses_falls_resumes_and_evaluates() {
    let (a, dir) = inline_run_near_the_edge("fall-a", "2000", FALL);
    let b = inline_near_the_edge("fall-b", "2000", FALL);
    assert_eq!(a, b, "the same seed gives the same run");
    let plain = inline_near_the_edge("fall-plain", "2000", &[]);
    assert_eq!(plain["fall_refusals"], 0);
    let refusals = a["fall_refusals"].as_u64().unwrap();
    assert!(refusals > 0, "the fall critics refused nothing: {a}");
    assert!(plain["irreversible_entries"].as_u64() > Some(0), "{plain}");
    assert!(
        a["irreversible_entries"].as_u64() <= plain["irreversible_entries"].as_u64(),
        "the fall check let the robot into the pit more often: {a} {plain}"
    );

    assert!(
        dir.join("checkpoint/fall.bin").is_file(),
        "the checkpoint keeps the fall agent"
    );
    let d = dir.to_str().unwrap();
    let resumed = run(
        &bin("lnt-learner"),
        &["train", "--resume", "--run-dir", d, "--steps", "2600"],
    );
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    let s = summary(&dir);
    assert_eq!(s["total_env_steps"], 2600);
    assert!(s["fall_refusals"].as_u64().unwrap() >= refusals);

    let eval = deploy(&["eval", "--checkpoint", d, "--steps", "200"]);
    assert!(eval.status.success(), "{}", stderr(&eval));
    let line: Value = serde_json::from_str(stdout(&eval).trim()).unwrap();
    assert_eq!(line["steps"].as_u64(), Some(200));
}

#[test]
fn a_refused_reset_action_is_replaced_or_taught_as_the_settings_say() {
    // Every run is the default's until the check first refuses a reset action: there the default
    // hard resets the env; the fall policy or a drawn action takes a reset step instead; or the
    // hard reset stays and the reset agent learns the refused action, so its updates part.
    let hard = inline_near_the_edge("fall-refused-hard", "2000", FALL);
    let refusals = |s: &Value| s["reset_refusals"].as_u64().unwrap();
    assert!(refusals(&hard) > 0, "no reset action was refused: {hard}");
    let with = |name: &str, setting: &str| {
        let mut flags = FALL.to_vec();
        flags.extend_from_slice(&["--set", setting]);
        let s = inline_near_the_edge(name, "2000", &flags);
        assert!(refusals(&s) > 0, "{setting}: {s}");
        assert_eq!(s["total_env_steps"], 2000, "{setting}");
        s
    };
    let steps = |s: &Value| (s["hard_resets"].as_u64(), s["reset_steps"].as_u64());
    for (name, refusal) in [
        ("fall-refused-policy", "lnt.reset_refusal=fall-policy"),
        ("fall-refused-drawn", "lnt.reset_refusal=resampled"),
    ] {
        let replaced = with(name, refusal);
        assert_ne!(
            steps(&hard),
            steps(&replaced),
            "{refusal}: the refused reset actions were not replaced"
        );
    }
    let taught = with("fall-refused-taught", "lnt.reset_refusal_record=zero-terminal");
    assert_ne!(hard, taught, "the reset agent was not taught its refused actions");
    // The fall critics at a discount of their own value other falls, and refuse other actions.
    let shorter = with("fall-refused-gamma", "lnt.fall_gamma=0.9");
    assert_ne!(hard, shorter, "the fall agent did not learn at its own discount");
}

#[test]
fn a_fall_check_that_refuses_nothing_leaves_the_run_as_it_is_without_it() {
    // The fall agent learns from its own minibatch stream: asked beside the reset critics with a
    // threshold its fresh critics do not reach (and, on pusher, where it is the default, before
    // its reset check begins at 20k steps), it changes no decision, and so no draw of the
    // forward and reset agents, no step and no evaluation.
    let head = ["--env", "pusher", "--steps", "1500", "--seed", "4"];
    let inert = ["--set", "lnt.fall_q_min=-0.99"];
    let checked = inline_summary("fall-inert", &head, &inert);
    let plain = inline_summary("fall-inert-plain", &head, &["--set", "lnt.fall_check=false"]);
    assert_eq!(checked["fall_refusals"], 0, "{checked}");
    assert_eq!(checked, plain, "an inert fall check changed the run");
}

#[test]
fn actor_processes_run_the_fall_check_and_check_settings_out_of_place_are_refused() {
    let dir = scratch("fall-processes");
    let d = dir.to_str().unwrap();
    let mut extra = vec!["--steps", "1500", "--actors", "2"];
    extra.extend_from_slice(NEAR_THE_EDGE);
    extra.extend_from_slice(FALL);
    let out = deploy(&train_args(d, &extra));
    assert!(out.status.success(), "{}", stderr(&out));
    let s = summary(&dir);
    assert_eq!(
        (s["total_env_steps"].as_u64(), s["actor_processes"].as_u64()),
        (Some(1500), Some(2)),
        "{s}"
    );
    assert!(s["learner_updates"].as_u64() > Some(100), "{s}");
    assert!(s["fall_refusals"].as_u64().is_some(), "{s}");

    let sq = scratch("fall-status-quo");
    let mut args = vec!["train", "--inline", "--mode", "status-quo", "--steps", "100"];
    args.extend_from_slice(FALL);
    args.extend_from_slice(&["--run-dir", sq.to_str().unwrap()]);
    refused(&run(&bin("lnt-learner"), &args), &["fall_check", "status-quo"]);
    // A setting of the reset check without the check itself is refused too, by name (pusher's
    // fall check, turned off, takes its reset check with it).
    let grace = scratch("fall-grace-alone");
    let g = grace.to_str().unwrap();
    let args = [
        "train",
        "--inline",
        "--env",
        "pusher",
        "--steps",
        "100",
        "--set",
        "lnt.fall_check=false",
        "--set",
        "lnt.reset_check_grace_steps=500",
        "--run-dir",
        g,
    ];
    refused(
        &run(&bin("lnt-learner"), &args),
        &["reset_check_grace_steps 500", "off"],
    );
}
