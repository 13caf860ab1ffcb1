//! `deploy/replay_entries.py` against the run it reads: a short cliff cheetah run with two
//! in-process actors, started 0.3 m from the edge so that its robot falls into the pit in every
//! forward episode, read back from its checkpoint's replay.

use lnt_tests::{SHORT, bin, run, scratch, stderr, stdout, summary};
use serde_json::Value;

fn script(args: &[&str]) -> std::process::Output {
    let mut all = vec!["deploy/replay_entries.py"];
    all.extend_from_slice(args);
    run(std::path::Path::new("python3"), &all)
}

#[test]
fn the_replay_tells_the_same_irreversible_entries_as_the_run() {
    let dir = scratch("replay-entries");
    let d = dir.to_str().unwrap();
    let mut args = vec![
        "train",
        "--inline",
        "--env",
        "cliff_cheetah",
        "--steps",
        "2000",
        "--actors",
        "1",
        "--seed",
        "3",
        "--set",
        "task.start_x=13.7",
    ];
    args.extend_from_slice(SHORT);
    args.extend_from_slice(&["--run-dir", d]);
    let out = run(&bin("lnt-learner"), &args);
    assert!(out.status.success(), "{}", stderr(&out));
    let s = summary(&dir);

    let out = script(&[d, "--list", "--obs", "0", "--every", "500"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    let lines: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect();
    let head = &lines[0];
    let entries = head["entries"].as_u64().unwrap();
    assert!(
        entries >= 1,
        "a robot started 0.3 m from the edge never fell: {text}"
    );
    assert_eq!(head["entries"], s["irreversible_entries"], "{text}");
    assert_eq!(
        head["entries_by_policy"]["reset"], s["irreversible_entries_reset"],
        "{text}"
    );
    assert_eq!(head["env_steps"], s["total_env_steps"]);
    assert_eq!(head["steps"]["forward"], s["forward_steps"]);
    assert_eq!(head["steps"]["reset"], s["reset_steps"]);
    let binned: u64 = head["entries_by_env_step"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(binned, entries);
    assert_eq!(lines.len() as u64, 1 + entries, "one line per entry");
    for e in &lines[1..] {
        // An entry is the step into the pit: the robot's x after it lies past the cliff at 14 m.
        assert!(e["next_obs"][0].as_f64().unwrap() > 14.0, "{e}");
        assert_eq!(e["phase_start_obs"].as_array().map(Vec::len), Some(1), "{e}");
        assert!(e["env_step"].as_u64().unwrap() < 3000, "{e}");
    }

    // Every stretch between hard resets that fell moved the robot past 13.9 m first (0.2 m
    // from its start), so each of them counts as a move that entered.
    let out = script(&[d, "--obs", "0", "--moves", "0.2"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    let m = &serde_json::from_str::<Value>(text.lines().next().unwrap()).unwrap()["moves"];
    let count = |k: &str| m[k].as_u64().unwrap_or_else(|| panic!("{k} in {m}"));
    let (stretches, moved, fell) = (
        count("stretches"),
        count("stretches_moved"),
        count("stretches_moved_entered"),
    );
    assert!(
        fell >= 1 && fell <= entries && fell <= moved && moved <= stretches,
        "{m}"
    );
    let delays = m["steps_from_move_to_entry"].as_array().unwrap();
    assert_eq!(delays.len() as u64, fell, "{m}");
    assert!(delays.iter().all(|x| x.as_u64().is_some()), "{m}");
    let later = script(&[d, "--obs", "0", "--moves", "0.2", "--from", "1000000"]);
    let later: Value = serde_json::from_str(stdout(&later).lines().next().unwrap()).unwrap();
    assert_eq!(later["moves"]["stretches"], 0, "no stretch begins past the run");
    let out = script(&[d, "--moves", "0.2"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--moves"), "{}", stderr(&out));

    // The reset attempts by the robot's distance from its start (x only, in metre bins): every
    // attempt the replay sees is one the run counted, and as many begin in the pit as it counted.
    let out = script(&[d, "--obs", "0", "--attempts", "13.7", "--bin", "1"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let a = serde_json::from_str::<Value>(stdout(&out).lines().next().unwrap()).unwrap()["attempts"].clone();
    let (fallen, aborted) = (&a["irreversible"], &a["after_abort"]);
    let count = |v: &Value, k: &str| v[k].as_u64().unwrap_or_else(|| panic!("{k} in {a}"));
    let mut seen = (
        count(fallen, "attempts") + count(aborted, "attempts"),
        count(fallen, "reached") + count(aborted, "reached"),
    );
    assert!(
        count(fallen, "attempts") >= 1,
        "the robot falls in every forward episode: {a}"
    );
    assert_eq!(
        Some(count(fallen, "attempts")),
        s["reset_success_by_origin"]["irreversible"][0].as_u64(),
        "{a}"
    );
    for cell in a["by_distance"].as_object().unwrap().values() {
        seen.0 += cell["attempts"].as_u64().unwrap();
        seen.1 += cell["reached"].as_u64().unwrap();
    }
    let counted: u64 = (s["reset_success_by_origin"].as_object().unwrap().values())
        .map(|v| v[0].as_u64().unwrap())
        .sum();
    assert!(
        seen.0 >= 1 && seen.0 <= counted && seen.1 <= seen.0,
        "{a} against {counted} attempts"
    );
    let out = script(&[d, "--obs", "0", "--attempts", "13.7,0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--attempts"), "{}", stderr(&out));

    // How soon each policy moved the robot toward its target (forward: on to 15 m, reset: back
    // to its start): every phase counted is one the run made, none pushed more than counted.
    let pushes = |extra: &[&str]| -> Value {
        let mut args = vec![d, "--obs", "0", "--pushes", "15:13.7", "--every", "500"];
        args.extend_from_slice(extra);
        let out = script(&args);
        assert!(out.status.success(), "{}", stderr(&out));
        serde_json::from_str::<Value>(stdout(&out).lines().next().unwrap()).unwrap()["pushes"].clone()
    };
    let p = pushes(&[]);
    let totals = |p: &Value, who: &str| -> (u64, u64) {
        let bins = p[who]["by_own_step"]
            .as_object()
            .unwrap_or_else(|| panic!("{who} in {p}"));
        bins.iter().fold((0, 0), |(n, k), (b, c)| {
            let (phases, pushed) = (c["phases"].as_u64().unwrap(), c["pushed"].as_u64().unwrap());
            assert!(pushed <= phases, "{p}");
            assert_eq!(b.parse::<u64>().unwrap() % 500, 0, "bins of --every: {p}");
            (n + phases, k + pushed)
        })
    };
    let (forward, reset) = (totals(&p, "forward"), totals(&p, "reset"));
    assert!(forward.0 >= 1, "the forward episodes begin 1.3 m from 15 m: {p}");
    // Cliff cheetah's episodes end only at their time limit: those that ran to it are at most
    // the forward steps over its length, the status quo's hard resets for them.
    assert!(forward.0 <= s["status_quo_hard_resets"].as_u64().unwrap(), "{p}");
    assert!(reset.0 <= seen.0, "{p}");
    // Nothing begins a billion metres away; nothing comes all the way to the target.
    assert_eq!(totals(&pushes(&["--far", "1e9"]), "forward"), (0, 0));
    assert_eq!(totals(&pushes(&["--share", "1"]), "forward").1, 0);
    for bad in [
        &["--pushes", "15"][..],
        &["--pushes", "15,1:13.7"],
        &["--pushes", "a:13.7"],
        &["--pushes", "15:13.7", "--share", "0"],
    ] {
        let mut args = vec![d, "--obs", "0"];
        args.extend_from_slice(bad);
        let out = script(&args);
        assert_eq!(out.status.code(), Some(2), "{bad:?}");
        assert!(stderr(&out).contains(bad[bad.len() - 2]), "{}", stderr(&out));
    }

    let out = script(&[dir.join("no-such").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", stdout(&out));
    assert!(stderr(&out).contains("replay-header.bin"), "{}", stderr(&out));
    let out = script(&[d, "--obs", "99"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--obs 99"), "{}", stderr(&out));
}
