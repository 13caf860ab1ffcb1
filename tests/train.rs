//! Training runs end to end: the real learner and actor processes started by `deploy/lnt`,
//! talking over iceoryx2 shared memory; the in-process mode; the standalone evaluator; bad input.

use lnt_tests::{
    SHORT, assert_nothing_left, assert_trained, bin, deploy, ready_learner, refused, run, scratch, shm_files,
    stderr, stdout, summary, train_args,
};
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

#[test]
fn two_actor_processes_train_evaluate_and_leave_nothing_behind() {
    let dir = scratch("two-actors");
    let d = dir.to_str().unwrap();
    let before = shm_files();
    let out = deploy(&train_args(d, &["--steps", "1500", "--actors", "2"]));
    let s = summary(&dir);
    assert_trained(&s, &out, 1500, 2);
    assert_eq!(s["actors"], 2);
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
    assert_nothing_left(&dir, &before);

    let eval = deploy(&["eval", "--checkpoint", d, "--steps", "300"]);
    assert!(eval.status.success(), "{}", stderr(&eval));
    let line: Value = serde_json::from_str(stdout(&eval).trim()).unwrap();
    assert_eq!(
        (line["steps"].as_u64(), line["trained_env_steps"].as_u64()),
        (Some(300), Some(1500))
    );
    assert!((0.0..=1.0).contains(&line["reward_per_step"].as_f64().unwrap()));

    // The same evaluation, step by step: pusher's 12 observations and 3 actions, 100-step
    // episodes, and the rewards that make the reported mean.
    let trace = dir.join("trace.csv");
    let t = trace.to_str().unwrap();
    let traced = deploy(&["eval", "--checkpoint", d, "--steps", "300", "--trace", t]);
    assert!(traced.status.success(), "{}", stderr(&traced));
    let text = std::fs::read_to_string(&trace).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header.len(), 4 + 12 + 3);
    assert_eq!(
        &header[..5],
        ["episode", "t", "reward_forward", "irreversible", "obs0"]
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 300);
    assert_eq!(
        (rows[99][0], rows[99][1], rows[100][0], rows[100][1]),
        (0.0, 99.0, 1.0, 0.0)
    );
    let mean = rows.iter().map(|r| r[2]).sum::<f64>() / 300.0;
    let reported = line["reward_per_step"].as_f64().unwrap();
    assert!((mean - reported).abs() < 1e-5, "{mean} against {reported}");
    refused(
        &deploy(&["eval", "--checkpoint", d, "--steps", "300", "--trace", t]),
        &["trace.csv", "exists"],
    );
    assert_eq!(
        std::fs::read_to_string(&trace).unwrap(),
        text,
        "the trace is kept"
    );

    // The reset evaluation beside it: 10 attempts, each a forward episode and T_r = 100 reset
    // steps from where it ended, step by step with --trace-resets.
    let resets = &line["resets"];
    assert_eq!(resets["attempts"].as_u64(), Some(10), "{line}");
    assert!(resets["successes"].as_u64().unwrap() <= 10);
    let trace = dir.join("resets.csv");
    let t = trace.to_str().unwrap();
    let traced = deploy(&["eval", "--checkpoint", d, "--trace-resets", t]);
    assert!(traced.status.success(), "{}", stderr(&traced));
    let again: Value = serde_json::from_str(stdout(&traced).trim()).unwrap();
    assert_eq!(
        again["resets"], line["resets"],
        "the same reset evaluation, traced"
    );
    let text = std::fs::read_to_string(&trace).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        &header[..6],
        ["attempt", "phase", "t", "reward_reset", "irreversible", "obs0"]
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    for attempt in 0..10 {
        let of = |phase: &str| {
            rows.iter()
                .filter(|r| r[0] == attempt.to_string() && r[1] == phase)
                .count()
        };
        assert!(of("forward") <= 100, "T_f = 100 at most");
        assert_eq!(of("reset"), 100, "attempt {attempt} runs T_r = 100 reset steps");
    }
    let metrics = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    let header: Vec<&str> = metrics.lines().next().unwrap().split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "eval_reset_success_rate")
        .unwrap();
    let last = metrics.lines().last().unwrap().split(',').nth(col).unwrap();
    assert!(
        last.parse::<f64>().is_ok_and(|v| (0.0..=1.0).contains(&v)),
        "{last}"
    );
}

fn inline_summary(tag: &str, seed: &str) -> Value {
    inline_summary_with(tag, seed, &[])
}

fn inline_summary_with(tag: &str, seed: &str, extra: &[&str]) -> Value {
    inline_run_with(tag, seed, extra).0
}

fn inline_run_with(tag: &str, seed: &str, extra: &[&str]) -> (Value, lnt_tests::Scratch) {
    lnt_tests::inline_run(tag, &["--steps", "1500", "--actors", "2", "--seed", seed], extra)
}

#[test]
fn inline_runs_repeat_bit_for_bit() {
    let a = inline_summary("inline-a", "5");
    let b = inline_summary("inline-b", "5");
    assert_eq!(a, b, "the same seed gives the same run");
    assert_eq!(a["total_env_steps"], 1500);
    // Another seed, over three actors whose shares of the budget differ by a step.
    let c = lnt_tests::inline_summary(
        "inline-c",
        &["--steps", "1501", "--actors", "3", "--seed", "6"],
        &[],
    );
    assert_ne!(
        a["eval_history"], c["eval_history"],
        "another seed gives another run"
    );
    assert_eq!(c["total_env_steps"], 1501, "the budget is exact: {c}");
}

const NORMALIZE: &[&str] = &[
    "--set",
    "forward.normalize_obs=true",
    "--set",
    "reset.normalize_obs=true",
];

#[test]
fn a_run_that_normalizes_observations_repeats_and_resumes_with_its_statistics() {
    let (a, dir) = inline_run_with("norm-a", "5", NORMALIZE);
    let b = inline_summary_with("norm-b", "5", NORMALIZE);
    assert_eq!(a, b, "the same seed gives the same run");
    let plain = inline_summary("norm-plain", "5");
    assert_ne!(
        a["eval_history"], plain["eval_history"],
        "normalization changes what is learned"
    );
    for f in ["forward_obs_stats.bin", "reset_obs_stats.bin"] {
        assert!(
            dir.join("checkpoint").join(f).is_file(),
            "the checkpoint keeps {f}"
        );
    }
    let d = dir.to_str().unwrap();
    let resumed = run(
        &bin("lnt-learner"),
        &["train", "--resume", "--run-dir", d, "--steps", "1800"],
    );
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    assert_eq!(summary(&dir)["total_env_steps"], 1800);
}

#[test]
fn a_run_with_potential_shaping_repeats_and_learns_otherwise_and_a_task_without_a_potential_is_refused() {
    let shaped: &[&str] = &["--set", "reset.potential_shaping=10"];
    let a = inline_summary_with("shape-a", "5", shaped);
    let b = inline_summary_with("shape-b", "5", shaped);
    assert_eq!(a, b, "the same seed gives the same run");
    let plain = inline_summary("shape-plain", "5");
    assert_ne!(
        a, plain,
        "shaping changes what the reset agent learns, and with it the run"
    );
    let dir = scratch("shape-refused");
    let out = run(
        &bin("lnt-learner"),
        &[
            "train",
            "--inline",
            "--env",
            "ball_in_cup",
            "--steps",
            "100",
            "--set",
            "reset.potential_shaping=10",
            "--run-dir",
            dir.to_str().unwrap(),
        ],
    );
    assert!(!out.status.success());
    assert!(
        stderr(&out).contains("potential_shaping needs a reset potential, and the task ball_in_cup has none"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn reset_only_trains_the_reset_policy_from_away_and_the_evaluator_follows() {
    let dir = scratch("reset-only");
    let mut args = vec![
        "train",
        "--inline",
        "--env",
        "peg_insertion",
        "--mode",
        "reset-only",
        "--steps",
        "800",
    ];
    args.extend_from_slice(SHORT);
    args.extend_from_slice(&["--run-dir", dir.to_str().unwrap()]);
    let out = run(&bin("lnt-learner"), &args);
    assert!(out.status.success(), "{}", stderr(&out));
    let s = summary(&dir);
    assert_eq!(
        (s["forward_steps"].as_u64(), s["reset_steps"].as_u64()),
        (Some(0), Some(800))
    );
    let episodes = s["hard_resets"].as_u64().unwrap();
    assert!(
        (16..=800).contains(&episodes),
        "a hard reset ends every reset episode (T_r = 50): {episodes}"
    );
    assert!(
        s["learner_updates"].as_u64().unwrap() > 0,
        "the reset agent learns"
    );
    let final_eval = s["final_eval_reward"].as_f64().unwrap();
    let out = run(
        &bin("lnt-evaluator"),
        &["eval", "--checkpoint", dir.to_str().unwrap()],
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let e: Value = serde_json::from_str(stdout(&out).trim()).unwrap();
    assert_eq!(
        e["reward_per_step"].as_f64(),
        Some(final_eval),
        "the saved reset policy, evaluated from away as in training"
    );
    assert_eq!(
        e["episodes"].as_u64(),
        Some(4),
        "200 steps in reset episodes of T_r = 50"
    );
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
    refused(
        &deploy(&["train", "--mode", "reset-only", "--run-dir", d]),
        &["pusher", "away"],
    );
    refused(
        &deploy(&[
            "train",
            "--mode",
            "status-quo",
            "--env",
            "peg_insertion",
            "--set",
            "learner.eval_policy=reset",
            "--run-dir",
            d,
        ]),
        &["eval_policy", "status-quo"],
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
