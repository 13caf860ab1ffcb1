//! Runs that stop before their end and go on: a crashed actor restarted by the supervisor, a
//! dead learner restarted from its checkpoint (or given up), SIGINT and SIGTERM, and `--resume`
//! from the checkpoint.

use lnt_tests::{
    SHORT, bin, deploy, processes_of, ready_learner, refused, run, scratch, send_signal, spawn_deploy,
    spawn_deploy_with, stderr, stdout, summary, train_args,
};
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn a_killed_actor_is_restarted_and_training_goes_on() {
    let dir = scratch("restart");
    let d = dir.to_str().unwrap();
    bin("lnt-learner");
    let child = spawn_deploy(&train_args(d, &["--steps", "4000", "--actors", "1"]), false);
    let started = Instant::now();
    let victim = loop {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "the actor never started"
        );
        // Killed only once the learner has its transitions, so that it counts two processes.
        let stepped = std::fs::read_to_string(dir.join("metrics.csv"))
            .ok()
            .and_then(|m| m.lines().last()?.split(',').nth(1)?.parse::<u64>().ok())
            .is_some_and(|env_steps| env_steps > 0);
        let actor = processes_of(&dir).into_iter().find(|l| l.contains("lnt-actor"));
        if let (Some(line), true) = (actor, stepped) {
            break line.split_whitespace().next().unwrap().to_string();
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    send_signal("-9", &victim);
    let out = child.wait_with_output().expect("deploy/lnt ends");
    assert!(out.status.success(), "the run failed: {}", stderr(&out));
    assert!(
        stderr(&out).contains("restarting"),
        "the supervisor restarted the actor: {}",
        stderr(&out)
    );
    let s = summary(&dir);
    assert_eq!(
        s["total_env_steps"], 4000,
        "the budget was spent after the restart: {s}"
    );
    assert_eq!(
        s["actor_processes"], 2,
        "a second process took over the rank: {s}"
    );
    assert!(processes_of(&dir).is_empty(), "{:?}", processes_of(&dir));
}

#[test]
fn the_budget_is_exact_however_often_actors_are_restarted() {
    let dir = scratch("restarts-budget");
    let d = dir.to_str().unwrap();
    bin("lnt-learner");
    let child = spawn_deploy(&train_args(d, &["--steps", "12000", "--actors", "2"]), false);
    let started = Instant::now();
    let mut kills = 0;
    while kills < 8 && started.elapsed() < Duration::from_secs(240) {
        std::thread::sleep(Duration::from_millis(700));
        let stepped = std::fs::read_to_string(dir.join("metrics.csv"))
            .ok()
            .and_then(|m| m.lines().last()?.split(',').nth(1)?.parse::<u64>().ok())
            .unwrap_or(0);
        if stepped >= 11_000 {
            break;
        }
        if let Some(line) = processes_of(&dir).into_iter().find(|l| l.contains("lnt-actor")) {
            send_signal("-9", line.split_whitespace().next().unwrap());
            kills += 1;
        }
    }
    let out = child.wait_with_output().expect("deploy/lnt ends");
    assert!(out.status.success(), "the run failed: {}", stderr(&out));
    let s = summary(&dir);
    assert!(kills >= 3, "only {kills} actors were killed: {s}");
    assert!(s["actor_processes"].as_u64().unwrap() > 2 + 2, "{s}");
    assert_eq!(
        s["total_env_steps"], 12000,
        "after {kills} restarts the run ends at its budget: {s}"
    );
    assert!(processes_of(&dir).is_empty(), "{:?}", processes_of(&dir));
}

#[test]
fn a_run_resumes_from_its_checkpoint() {
    let dir = scratch("resume");
    let d = dir.to_str().unwrap();
    let first = run(
        &bin("lnt-learner"),
        &[&["train", "--inline", "--steps", "800", "--run-dir", d], SHORT].concat(),
    );
    assert!(first.status.success(), "{}", stderr(&first));
    let before = summary(&dir);
    let again = run(
        &bin("lnt-learner"),
        &["train", "--inline", "--steps", "800", "--run-dir", d],
    );
    refused(&again, &["already holds a run", "--resume"]);
    refused(
        &run(
            &bin("lnt-learner"),
            &["train", "--resume", "--run-dir", d, "--steps", "500"],
        ),
        &["--steps 500"],
    );
    let resumed = run(
        &bin("lnt-learner"),
        &["train", "--resume", "--run-dir", d, "--steps", "1600"],
    );
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    let after = summary(&dir);
    assert_eq!(after["total_env_steps"], 1600);
    let (u0, u1) = (
        before["learner_updates"].as_u64().unwrap(),
        after["learner_updates"].as_u64().unwrap(),
    );
    assert!(u1 > u0, "the agents went on learning: {u0} -> {u1}");
    let evals = after["eval_history"].as_array().unwrap();
    assert_eq!(
        &evals[..before["eval_history"].as_array().unwrap().len()],
        before["eval_history"].as_array().unwrap()
    );
    assert!(evals.last().unwrap()[0] == 1600, "the history goes on: {evals:?}");
}

#[test]
fn an_interrupted_run_resumes_to_the_updates_of_one_that_was_not() {
    let (reference, cut) = (scratch("whole"), scratch("cut"));
    let train = |dir: &Path| {
        let d = dir.to_str().unwrap().to_string();
        let args = [
            &["train", "--inline", "--steps", "2000", "--run-dir", &d][..],
            SHORT,
        ]
        .concat();
        Command::new(bin("lnt-learner"))
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let whole = train(&reference).wait_with_output().unwrap();
    assert!(whole.status.success(), "{}", stderr(&whole));
    let child = train(&cut);
    let started = Instant::now();
    while !std::fs::read_to_string(cut.join("metrics.csv")).is_ok_and(|m| m.lines().count() > 1) {
        assert!(started.elapsed() < Duration::from_secs(60), "no metrics");
        std::thread::sleep(Duration::from_millis(20));
    }
    send_signal("-INT", &child.id().to_string());
    let stopped = child.wait_with_output().unwrap();
    assert_eq!(stopped.status.code(), Some(130), "{}", stderr(&stopped));
    let d = cut.to_str().unwrap();
    let resumed = run(&bin("lnt-learner"), &["train", "--resume", "--run-dir", d]);
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    let (a, b) = (summary(&reference), summary(&cut));
    assert_eq!(b["total_env_steps"], 2000);
    assert_eq!(
        a["learner_updates"], b["learner_updates"],
        "the updates owed at the signal are paid after it"
    );
    // The last evaluation (at the budget, a multiple of eval_every) scores the saved policy.
    for (dir, s) in [(&reference, &a), (&cut, &b)] {
        let eval = deploy(&["eval", "--checkpoint", dir.to_str().unwrap()]);
        assert!(eval.status.success(), "{}", stderr(&eval));
        let line: Value = serde_json::from_str(stdout(&eval).trim()).unwrap();
        assert_eq!(line["reward_per_step"], s["final_eval_reward"], "{line} {s}");
    }
    refused(
        &run(&bin("lnt-learner"), &["train", "--resume", "--run-dir", d]),
        &["has finished", "--steps"],
    );
}

#[test]
fn a_signal_stops_every_process_and_keeps_the_checkpoint() {
    bin("lnt-learner");
    // Ctrl-C reaches the whole process group; a service manager sends SIGTERM to the script.
    for (signal, whole_group) in [("-INT", true), ("-TERM", false)] {
        let dir = scratch(&format!("signal{signal}"));
        let d = dir.to_str().unwrap();
        let child = spawn_deploy(&train_args(d, &["--steps", "100000", "--actors", "2"]), true);
        let started = Instant::now();
        while processes_of(&dir)
            .iter()
            .filter(|l| l.contains("lnt-actor"))
            .count()
            < 2
        {
            assert!(
                started.elapsed() < Duration::from_secs(60),
                "the actors never started"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
        std::thread::sleep(Duration::from_secs(2));
        let target = if whole_group {
            format!("-{}", child.id())
        } else {
            child.id().to_string()
        };
        send_signal(signal, &target);
        let out = child.wait_with_output().expect("deploy/lnt ends");
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(130), "{signal}: {err}");
        assert!(err.contains("--resume"), "{signal}: says how to go on: {err}");
        let s = summary(&dir);
        assert_eq!(s["interrupted"], true, "{s}");
        let steps = s["total_env_steps"].as_u64().unwrap();
        assert!(steps > 0 && steps < 100_000, "{s}");
        assert!(dir.join("checkpoint/manifest.toml").exists());
        assert!(
            processes_of(&dir).is_empty(),
            "{signal}: no process is left: {:?}",
            processes_of(&dir)
        );
    }
}

#[test]
fn an_actor_never_outlives_a_dead_learner() {
    // Killed early, the learner leaves the actor waiting for its first hard reset (a request to
    // a dead process can stay connected); killed later, stepping through the decisions a
    // warm-up allows ahead.
    for (i, after) in [Duration::from_millis(100), Duration::from_secs(2)]
        .into_iter()
        .enumerate()
    {
        let dir = scratch(&format!("dead-learner-{i}"));
        let run_dir = dir.join("run");
        let mut learner = ready_learner(
            &run_dir,
            &dir.join("launch"),
            &["--set", "forward.warmup_steps=100000"],
        );
        let actor = Command::new(bin("lnt-actor"))
            .args(["run", "--run-dir", run_dir.to_str().unwrap(), "--rank", "0"])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(after);
        send_signal("-9", &learner.id().to_string());
        let _ = learner.wait();
        let started = Instant::now();
        let out = actor.wait_with_output().unwrap();
        assert!(
            started.elapsed() < Duration::from_secs(40),
            "killed after {after:?}: the actor gave up in time"
        );
        assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
        assert!(stderr(&out).contains("the learner is gone"), "{}", stderr(&out));
    }
}

#[test]
fn a_signal_in_the_first_moments_leaves_nothing_behind() {
    bin("lnt-learner");
    // Before the learner is ready it cannot take SIGINT (a background job starts with it
    // ignored); the supervisor passes it on again once it is. Whenever the signal lands, the run
    // ends and no process of it is left.
    for (i, (signal, whole_group, after_ms)) in [
        ("-INT", true, 20),
        ("-INT", false, 20),
        ("-INT", true, 60),
        ("-TERM", false, 30),
    ]
    .into_iter()
    .enumerate()
    {
        let dir = scratch(&format!("early-signal-{i}"));
        let d = dir.to_str().unwrap();
        let mut child = spawn_deploy(&train_args(d, &["--steps", "100000"]), true);
        std::thread::sleep(Duration::from_millis(after_ms));
        let target = if whole_group {
            format!("-{}", child.id())
        } else {
            child.id().to_string()
        };
        send_signal(signal, &target);
        let started = Instant::now();
        let status = loop {
            if let Some(status) = child.try_wait().expect("deploy/lnt can be waited for") {
                break status;
            }
            if started.elapsed() > Duration::from_secs(60) {
                // What was running (were actors started, so the script never saw the signal?)
                // and what the script said, for the next one who meets this.
                let running = processes_of(&dir);
                send_signal("-KILL", &format!("-{}", child.id()));
                let out = child.wait_with_output().expect("deploy/lnt can be waited for");
                panic!(
                    "{signal} after {after_ms} ms: the run did not end within 60 s; running then: {running:?}; its stderr: {}",
                    stderr(&out)
                );
            }
            std::thread::sleep(Duration::from_millis(50));
        };
        // A signal that lands before the script could trap it ends the script by the signal
        // itself, before any learner was started.
        let code = status.code();
        assert!(
            code == Some(130) || code.is_none(),
            "{signal} after {after_ms} ms: {code:?}"
        );
        std::thread::sleep(Duration::from_millis(300));
        assert!(
            processes_of(&dir).is_empty(),
            "{signal} after {after_ms} ms: no process is left: {:?}",
            processes_of(&dir)
        );
    }
}

/// The pid of the learner of the run in `dir` once an actor of it runs, and no other than `not`.
fn running_learner(dir: &Path, not: &[String]) -> String {
    let started = Instant::now();
    loop {
        let listed = processes_of(dir);
        let learner = listed
            .iter()
            .find(|l| l.contains("lnt-learner train"))
            .map(|l| l.split_whitespace().next().unwrap().to_string());
        if let Some(pid) = learner
            && listed.iter().any(|l| l.contains("lnt-actor"))
            && !not.contains(&pid)
        {
            return pid;
        }
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "no (new) learner with an actor: {listed:?}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn a_killed_learner_is_restarted_from_its_checkpoint_and_the_run_ends_at_its_budget() {
    bin("lnt-learner");
    let dir = scratch("restarted-learner");
    let d = dir.to_str().unwrap();
    let args = train_args(d, &["--steps", "3000", "--set", "learner.checkpoint_every_s=1"]);
    let child = spawn_deploy(&args, false);
    let first = running_learner(&dir, &[]);
    // Past the first periodic checkpoint, with env steps in it.
    let started = Instant::now();
    while !std::fs::read_to_string(dir.join("metrics.csv")).is_ok_and(|m| m.lines().count() > 2) {
        assert!(started.elapsed() < Duration::from_secs(60), "no metrics");
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(1200));
    send_signal("-9", &first);
    let out = child.wait_with_output().expect("deploy/lnt ends");
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(
        err.contains("killed by signal 9") && err.contains("restarting it from its last checkpoint"),
        "{err}"
    );
    let s = summary(&dir);
    assert_eq!(s["total_env_steps"], 3000, "the budget is exact: {s}");
    let evals = s["eval_history"].as_array().unwrap();
    assert_eq!(evals.last().unwrap()[0], 3000, "{evals:?}");
    assert!(processes_of(&dir).is_empty(), "{:?}", processes_of(&dir));
}

#[test]
fn a_learner_that_dies_again_at_once_is_given_up() {
    bin("lnt-learner");
    let dir = scratch("doomed-learner");
    let d = dir.to_str().unwrap();
    let child = spawn_deploy(&train_args(d, &["--steps", "100000"]), false);
    let first = running_learner(&dir, &[]);
    send_signal("-9", &first);
    let second = running_learner(&dir, std::slice::from_ref(&first));
    send_signal("-9", &second);
    let out = child.wait_with_output().expect("deploy/lnt ends");
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("restart 1 of") && err.contains("not restarting it again") && err.contains("--resume"),
        "{err}"
    );
    assert!(processes_of(&dir).is_empty(), "{:?}", processes_of(&dir));
}

#[test]
fn a_killed_learner_ends_the_run_with_code_1_and_says_so_when_restarts_are_off() {
    bin("lnt-learner");
    let dir = scratch("killed-learner");
    let d = dir.to_str().unwrap();
    let child = spawn_deploy_with(
        &train_args(d, &["--steps", "100000"]),
        false,
        &[("LNT_MAX_LEARNER_RESTARTS", "0")],
    );
    send_signal("-9", &running_learner(&dir, &[]));
    let out = child.wait_with_output().expect("deploy/lnt ends");
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("killed by signal 9") && err.contains("--resume"),
        "{err}"
    );
    assert!(processes_of(&dir).is_empty(), "{:?}", processes_of(&dir));
}
