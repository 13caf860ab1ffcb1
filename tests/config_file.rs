//! `train --config FILE`: a run repeated from its own `config.toml`, flags winning over the
//! file, and bad files refused by name.

use lnt_tests::{bin, inline_run, refused, run, scratch, stderr, timeless_summary};
use std::path::Path;

fn train(args: &[&str]) -> std::process::Output {
    let mut all = vec!["train"];
    all.extend_from_slice(args);
    run(&bin("lnt-learner"), &all)
}

#[test]
fn a_run_repeats_from_its_config_file_and_a_flag_wins_over_the_file() {
    let (a, first) = inline_run(
        "config-a",
        &["--steps", "1500", "--seed", "5"],
        &["--set", "reset.tau=0.01"],
    );
    let file = first.join("config.toml");
    let (f, b) = (file.to_str().unwrap(), scratch("config-b"));
    let out = train(&["--inline", "--config", f, "--run-dir", b.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(timeless_summary(&b), a, "the file's run, again");

    let c = scratch("config-c");
    let flags = [
        "--inline", "--config", f, "--seed", "6", "--q-min", "30", "--steps", "600",
    ];
    let out = train(
        &[
            &flags[..],
            &["--set", "reset.gamma=0.98", "--run-dir", c.to_str().unwrap()],
        ]
        .concat(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let config = std::fs::read_to_string(c.join("config.toml")).unwrap();
    for line in [
        "seed = 6",
        "q_min = 30.0",
        "steps = 600",
        "tau = 0.01",
        "gamma = 0.98",
    ] {
        assert!(config.lines().any(|l| l == line), "{line} in\n{config}");
    }
}

#[test]
fn bad_config_files_are_refused_by_name() {
    let dir = scratch("config-bad");
    let d = dir.join("run");
    let d = d.to_str().unwrap();
    let missing = dir.join("none.toml");
    refused(
        &train(&["--inline", "--config", missing.to_str().unwrap(), "--run-dir", d]),
        &["none.toml"],
    );
    let cases = [
        ("[lnt]\nq_min = \"high\"\n", "lnt.q_min"),
        ("[reset]\nspeed = 3\n", "speed"),
        ("[run]\nenv = \"pusher\"\nspeed = 3\n", "run.speed"),
        ("[lnt\n", "line 1"),
    ];
    for (i, (text, name)) in cases.iter().enumerate() {
        let f = dir.join(format!("bad{i}.toml"));
        std::fs::write(&f, text).unwrap();
        refused(
            &train(&["--inline", "--config", f.to_str().unwrap(), "--run-dir", d]),
            &["--config", name],
        );
    }
    // A flag that chooses other defaults than the file's.
    let clashes = [
        (
            "[run]\nenv = \"pusher\"\n",
            ["--env", "cliff_walker"],
            ["differs", "pusher"],
        ),
        (
            "[lnt]\nmode = \"lnt\"\n",
            ["--mode", "status-quo"],
            ["--mode", "lnt.mode"],
        ),
        (
            "[run]\npreset = \"paper\"\n",
            ["--preset", "quick"],
            ["--preset", "run.preset"],
        ),
    ];
    for (i, (text, flag, names)) in clashes.iter().enumerate() {
        let f = dir.join(format!("clash{i}.toml"));
        std::fs::write(&f, text).unwrap();
        let f = f.to_str().unwrap();
        refused(
            &train(&["--inline", "--config", f, flag[0], flag[1], "--run-dir", d]),
            names,
        );
    }
    let pusher = dir.join("clash0.toml");
    let p = pusher.to_str().unwrap();
    let out = train(&["--resume", "--config", p, "--run-dir", d]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(!Path::new(d).join("summary.json").exists(), "nothing was run");
}
