//! Training runs end to end: the real learner and actor processes started by `deploy/lnt`,
//! talking over iceoryx2 shared memory; the in-process mode; the standalone evaluator; bad input.

use lnt_tests::{bin, deploy, run, scratch, stderr, stdout};
use serde_json::Value;
use std::collections::BTreeSet;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Settings that make a short run learn at once and evaluate often.
const SHORT: &[&str] = &[
    "--set",
    "forward.warmup_steps=200",
    "--set",
    "reset.warmup_steps=200",
    "--set",
    "learner.eval_every=500",
    "--set",
    "learner.eval_steps=200",
];

fn summary(dir: &Path) -> Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("valid JSON")
}

fn shm_files() -> BTreeSet<String> {
    std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default()
}

fn processes_of(dir: &Path) -> Vec<String> {
    let out = Command::new("pgrep")
        .args(["-af", &dir.to_string_lossy()])
        .output()
        .expect("pgrep runs");
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter(|l| l.contains("lnt-actor") || l.contains("lnt-learner"))
        .map(String::from)
        .collect()
}

fn train_args<'a>(dir: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec!["train", "--run-dir", dir, "--overwrite"];
    a.extend_from_slice(SHORT);
    a.extend_from_slice(extra);
    a
}

#[test]
fn two_actor_processes_train_evaluate_and_leave_nothing_behind() {
    let dir = scratch("two-actors");
    let d = dir.to_str().unwrap();
    let before = shm_files();
    let out = deploy(&train_args(d, &["--steps", "1500", "--actors", "2"]));
    assert!(out.status.success(), "train failed: {}", stderr(&out));
    let s = summary(&dir);
    assert_eq!(s["total_env_steps"], 1500, "{s}");
    assert_eq!(s["actors"], 2);
    assert_eq!(
        s["actor_processes"],
        2,
        "both actors sent transitions, and neither was restarted: {}",
        stderr(&out)
    );
    assert!(
        s["learner_updates"].as_u64().unwrap() > 100,
        "the learner trained: {s}"
    );
    let evals = s["eval_history"].as_array().unwrap();
    assert!(evals.len() >= 3, "the evaluator reported: {s}");
    assert!(
        evals
            .iter()
            .all(|e| (0.0..=1.0).contains(&e[1].as_f64().unwrap()))
    );
    assert_eq!(s["refused_transitions"], 0);
    for f in [
        "config.toml",
        "metrics.csv",
        "checkpoint/manifest.toml",
        "eval_reward.png",
        "hard_resets.png",
    ] {
        assert!(dir.join(f).exists(), "{f} was written");
    }
    let metrics = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    assert!(metrics.lines().count() >= 2 && metrics.starts_with("wall_s,env_steps"));
    assert!(std::fs::read_dir(&dir).unwrap().any(|e| {
        e.unwrap()
            .file_name()
            .to_string_lossy()
            .starts_with("events.out.tfevents")
    }));
    assert!(
        processes_of(&dir).is_empty(),
        "no process is left: {:?}",
        processes_of(&dir)
    );
    let left: Vec<String> = shm_files()
        .difference(&before)
        .filter(|f| !f.ends_with(".global_mgmt"))
        .cloned()
        .collect();
    assert!(left.is_empty(), "shared memory left behind: {left:?}");

    let eval = deploy(&["eval", "--checkpoint", d, "--steps", "300"]);
    assert!(eval.status.success(), "{}", stderr(&eval));
    let line: Value = serde_json::from_str(stdout(&eval).trim()).unwrap();
    assert_eq!(
        (line["steps"].as_u64(), line["trained_env_steps"].as_u64()),
        (Some(300), Some(1500))
    );
    assert!((0.0..=1.0).contains(&line["reward_per_step"].as_f64().unwrap()));
}

#[test]
fn a_killed_actor_is_restarted_and_training_goes_on() {
    let dir = scratch("restart");
    let d = dir.to_str().unwrap();
    bin("lnt-learner");
    let child = Command::new(lnt_tests::root().join("deploy/lnt"))
        .args(train_args(d, &["--steps", "4000", "--actors", "1"]))
        .env("LNT_SKIP_BUILD", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("deploy/lnt starts");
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
    assert!(
        Command::new("kill")
            .args(["-9", &victim])
            .status()
            .unwrap()
            .success()
    );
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
    assert!(processes_of(&dir).is_empty());
}

fn inline_summary(tag: &str, seed: &str) -> Value {
    let dir = scratch(tag);
    let mut args = vec![
        "train", "--inline", "--steps", "1500", "--actors", "2", "--seed", seed,
    ];
    args.extend_from_slice(SHORT);
    args.extend_from_slice(&["--run-dir", dir.to_str().unwrap()]);
    let out = run(&bin("lnt-learner"), &args);
    assert!(out.status.success(), "{}", stderr(&out));
    let mut s = summary(&dir);
    for timing in ["wall_s", "env_steps_per_s", "updates_per_s", "actor_ipc_fraction"] {
        s.as_object_mut().unwrap().remove(timing);
    }
    s
}

#[test]
fn inline_runs_repeat_bit_for_bit() {
    let a = inline_summary("inline-a", "5");
    let b = inline_summary("inline-b", "5");
    assert_eq!(a, b, "the same seed gives the same run");
    assert_eq!(a["total_env_steps"], 1500);
    let c = inline_summary("inline-c", "6");
    assert_ne!(
        a["eval_history"], c["eval_history"],
        "another seed gives another run"
    );
}

fn refused(out: &std::process::Output, needles: &[&str]) {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(2), "exit code 2 expected: {err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "stderr should name {n:?}: {err}");
    }
}

#[test]
fn bad_training_input_is_refused_by_name() {
    let dir = scratch("bad-train");
    let d = dir.join("run");
    let d = d.to_str().unwrap();
    refused(
        &deploy(&["train", "--env", "hopper", "--run-dir", d]),
        &["unknown task 'hopper'"],
    );
    refused(
        &deploy(&["train", "--steps", "-5", "--run-dir", d]),
        &["--steps", "-5"],
    );
    refused(&deploy(&["train", "--steps", "0", "--run-dir", d]), &["--steps"]);
    refused(
        &deploy(&["train", "--set", "reset.taw=0.1", "--run-dir", d]),
        &["taw"],
    );
    refused(
        &deploy(&["train", "--inline", "--manual-resets", "--run-dir", d]),
        &["manual resets"],
    );
    refused(
        &deploy(&["train", "--seed", "-1", "--run-dir", d]),
        &["--seed", "-1"],
    );
    refused(
        &deploy(&["train", "--inline", "--set", "run.inline=false", "--run-dir", d]),
        &["run.inline", "--inline"],
    );
    refused(
        &deploy(&["train", "--q-min", "1000", "--run-dir", d]),
        &["q_min 1000", "never"],
    );
    refused(
        &deploy(&["train", "--ensemble", "100000", "--run-dir", d]),
        &["GB of memory", "reset agent"],
    );
    assert!(!Path::new(d).exists(), "nothing is created for a refused run");
    let file = dir.join("a-file");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(&file, "mine").unwrap();
    refused(
        &deploy(&["train", "--run-dir", file.to_str().unwrap()]),
        &["is a file, not a directory"],
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine");
}

#[test]
fn unreadable_and_corrupt_checkpoints_are_refused_by_name() {
    let dir = scratch("bad-checkpoint");
    refused(
        &deploy(&["eval", "--checkpoint", dir.join("none").to_str().unwrap()]),
        &["no checkpoint"],
    );
    let run_dir = dir.join("run");
    let out = run(
        &bin("lnt-learner"),
        &[
            &[
                "train",
                "--inline",
                "--steps",
                "400",
                "--run-dir",
                run_dir.to_str().unwrap(),
            ],
            SHORT,
        ]
        .concat(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let snapshot = run_dir.join("checkpoint/snapshot.bin");
    let mut bytes = std::fs::read(&snapshot).unwrap();
    bytes[100] ^= 0x10;
    std::fs::write(&snapshot, &bytes).unwrap();
    refused(
        &deploy(&["eval", "--checkpoint", run_dir.to_str().unwrap()]),
        &["snapshot.bin", "corrupt"],
    );
    std::fs::write(run_dir.join("checkpoint/manifest.toml"), "format = 1\n[config]\n").unwrap();
    refused(
        &deploy(&["eval", "--checkpoint", run_dir.to_str().unwrap()]),
        &["manifest.toml"],
    );
    refused(
        &deploy(&["eval", "--checkpoint", run_dir.to_str().unwrap(), "--steps", "0"]),
        &["--steps"],
    );
}

#[test]
fn an_actor_refuses_a_snapshot_of_another_layout() {
    let dir = scratch("other-layout");
    let (learner_dir, actor_dir) = (dir.join("learner"), dir.join("actor"));
    let mut learner = ready_learner(&learner_dir, &dir.join("launch"), &[]);
    // The same run, but the actor believes in other network sizes.
    std::fs::create_dir_all(&actor_dir).unwrap();
    let config = std::fs::read_to_string(learner_dir.join("config.toml")).unwrap();
    let other = config.replacen("hidden1 = 400", "hidden1 = 300", 2);
    assert_ne!(other, config);
    std::fs::write(actor_dir.join("config.toml"), other).unwrap();
    let actor = run(
        &bin("lnt-actor"),
        &["run", "--run-dir", actor_dir.to_str().unwrap(), "--rank", "0"],
    );
    let _ = Command::new("kill")
        .args(["-TERM", &learner.id().to_string()])
        .status();
    let _ = learner.wait();
    refused(&actor, &["snapshot", "layout"]);
}

/// Starts a learner process with no actors and waits until it is ready; returns it.
fn ready_learner(run_dir: &Path, launch: &Path, extra: &[&str]) -> std::process::Child {
    let child = Command::new(bin("lnt-learner"))
        .args([
            "train",
            "--steps",
            "100000",
            "--run-dir",
            run_dir.to_str().unwrap(),
            "--launch-file",
        ])
        .arg(launch)
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while !std::fs::read_to_string(launch).is_ok_and(|t| t.contains("ready=1")) {
        assert!(
            started.elapsed() < Duration::from_secs(30),
            "the learner never got ready"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    child
}

#[test]
fn the_evaluator_follows_a_live_learner() {
    let dir = scratch("live");
    let run_dir = dir.join("run");
    let mut learner = ready_learner(&run_dir, &dir.join("launch"), &[]);
    let d = run_dir.to_str().unwrap();
    let out = deploy(&["eval", "--live", d, "--evaluations", "1", "--steps", "150"]);
    let _ = Command::new("kill")
        .args(["-TERM", &learner.id().to_string()])
        .status();
    let _ = learner.wait();
    assert!(out.status.success(), "{}", stderr(&out));
    let line: Value = serde_json::from_str(stdout(&out).trim()).expect("one JSON line");
    assert_eq!(
        line["snapshot_version"], 1,
        "the learner's first snapshot, delivered late: {line}"
    );
    assert_eq!(line["steps"], 150);
    let late = deploy(&["eval", "--live", d, "--evaluations", "1"]);
    assert_eq!(late.status.code(), Some(1), "{}", stderr(&late));
    assert!(stderr(&late).contains("no learner"), "{}", stderr(&late));
}

#[test]
fn manual_resets_wait_for_a_person_at_the_terminal() {
    let dir = scratch("manual");
    let d = dir.join("run");
    let mut child = Command::new(lnt_tests::root().join("deploy/lnt"))
        .args(train_args(
            d.to_str().unwrap(),
            &["--steps", "600", "--manual-resets", "--mode", "status-quo"],
        ))
        .env("LNT_SKIP_BUILD", "1")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The person: presses Enter now and then, as long as the run lasts.
    let mut stdin = child.stdin.take().unwrap();
    let person = std::thread::spawn(move || {
        use std::io::Write;
        while stdin.write_all(b"\n").and_then(|()| stdin.flush()).is_ok() {
            std::thread::sleep(Duration::from_millis(20));
        }
    });
    let out = child.wait_with_output().unwrap();
    let _ = person.join();
    assert!(out.status.success(), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(
        err.contains("needs a hard reset") && err.contains("press Enter"),
        "{err}"
    );
    let s = summary(&d);
    assert_eq!(
        s["hard_resets"], 6,
        "the episodic protocol: one per 100-step episode: {s}"
    );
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
    assert!(
        Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status()
            .unwrap()
            .success()
    );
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
    use std::os::unix::process::CommandExt;
    bin("lnt-learner");
    // Ctrl-C reaches the whole process group; a service manager sends SIGTERM to the script.
    for (signal, whole_group) in [("-INT", true), ("-TERM", false)] {
        let dir = scratch(&format!("signal{signal}"));
        let d = dir.to_str().unwrap();
        let child = Command::new(lnt_tests::root().join("deploy/lnt"))
            .args(train_args(d, &["--steps", "100000", "--actors", "2"]))
            .env("LNT_SKIP_BUILD", "1")
            .process_group(0)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("deploy/lnt starts");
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
        assert!(
            Command::new("kill")
                .args([signal, "--", &target])
                .status()
                .unwrap()
                .success()
        );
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
    let dir = scratch("dead-learner");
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
    std::thread::sleep(Duration::from_secs(2));
    assert!(
        Command::new("kill")
            .args(["-9", &learner.id().to_string()])
            .status()
            .unwrap()
            .success()
    );
    let _ = learner.wait();
    let started = Instant::now();
    let out = actor.wait_with_output().unwrap();
    assert!(
        started.elapsed() < Duration::from_secs(40),
        "the actor gave up in time"
    );
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(stderr(&out).contains("the learner is gone"), "{}", stderr(&out));
}

#[test]
fn a_new_run_never_mixes_with_what_an_earlier_one_left() {
    let dir = scratch("leftovers");
    let d = dir.to_str().unwrap();
    std::fs::create_dir_all(&dir).unwrap();
    // What a run that crashed before its first checkpoint leaves behind.
    std::fs::write(dir.join("metrics.csv"), "wall_s,env_steps\n1.0,12345\n").unwrap();
    std::fs::write(dir.join("events.out.tfevents.1.crashed.1.0"), b"old").unwrap();
    let learner = |extra: &[&str]| {
        let base = ["train", "--inline", "--steps", "600", "--run-dir", d];
        run(&bin("lnt-learner"), &[&base[..], SHORT, extra].concat())
    };
    refused(
        &learner(&[]),
        &["already holds a run", "metrics.csv", "--overwrite"],
    );
    assert!(
        dir.join("events.out.tfevents.1.crashed.1.0").exists(),
        "nothing was lost"
    );
    let out = learner(&["--overwrite"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let csv = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    assert!(!csv.contains("12345"), "the old rows are gone: {csv}");
    assert_eq!(
        csv.lines().filter(|l| l.starts_with("wall_s")).count(),
        1,
        "{csv}"
    );
    let events: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with("events.out"))
        .collect();
    assert_eq!(events.len(), 1, "only the new run's event file");
}
