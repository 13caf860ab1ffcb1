//! `deploy/lnt gridworld` on bad input: a clear message naming the problem, exit code 2, no
//! panic, and nothing already stored lost.

use lnt_tests::{bin, deploy, run, scratch, stderr, stdout};
use std::path::Path;

/// Runs `lnt-learner gridworld` with `args`.
fn gridworld(args: &[&str]) -> std::process::Output {
    let mut all = vec!["gridworld"];
    all.extend_from_slice(args);
    run(&bin("lnt-learner"), &all)
}

fn assert_refused(out: &std::process::Output, needles: &[&str]) {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(2), "exit code 2 expected; stderr: {err}");
    assert!(!err.contains("panicked"), "no panic: {err}");
    for n in needles {
        assert!(err.contains(n), "stderr should name {n:?}: {err}");
    }
}

fn layout_file(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

#[test]
fn unknown_layout_name_is_refused() {
    let dir = scratch("unknown-layout");
    let run_dir = dir.join("run");
    let out = gridworld(&["--layout", "labyrinth", "--run-dir", run_dir.to_str().unwrap()]);
    assert_refused(&out, &["unknown layout 'labyrinth'", "absorbing", "two-goals"]);
    assert!(!run_dir.exists(), "nothing is created for a refused study");
}

#[test]
fn malformed_layout_files_are_refused_by_name() {
    let dir = scratch("malformed");
    let cases = [
        ("no-start.txt", "....\n..G.\n", vec!["no start cell"]),
        (
            "two-starts.txt",
            "S..\n.SG\n",
            vec!["two start cells", "line 2, column 2"],
        ),
        ("ragged.txt", "S...\n..G\n", vec!["ragged rows", "line 2"]),
        (
            "unknown-char.txt",
            "S.?\n..G\n",
            vec!["unknown character '?'", "line 1, column 3"],
        ),
        ("empty.txt", "\n", vec!["no rows"]),
    ];
    for (name, text, needles) in cases {
        let path = layout_file(&dir, name, text);
        let run_dir = dir.join(format!("run-{name}"));
        let out = gridworld(&["--layout", &path, "--run-dir", run_dir.to_str().unwrap()]);
        let mut all = vec![name];
        all.extend(needles);
        assert_refused(&out, &all);
    }
}

#[test]
fn q_min_that_is_not_a_number_is_refused() {
    let out = gridworld(&["--q-min", "0,abc"]);
    assert_refused(&out, &["abc", "--q-min"]);
    let out = gridworld(&["--q-min", "NaN"]);
    assert_refused(&out, &["--q-min", "not a finite number"]);
}

#[test]
fn zero_seeds_and_other_bad_numbers_are_refused() {
    assert_refused(&gridworld(&["--seeds", "0"]), &["--seeds"]);
    assert_refused(&gridworld(&["--gamma", "1.5"]), &["--gamma"]);
    assert_refused(&gridworld(&["--eps-forward", "-0.1"]), &["--eps-forward"]);
    assert_refused(&gridworld(&["--forward-steps", "0"]), &["--forward-steps"]);
    assert_refused(&gridworld(&["--reset-init", "1,0"]), &["--reset-init"]);
    assert_refused(
        &gridworld(&["--abort-rule", "median"]),
        &["median", "--abort-rule"],
    );
    assert_refused(&gridworld(&["--mode", "episodic"]), &["episodic", "--mode"]);
}

#[test]
fn an_earlier_summary_is_never_overwritten_unasked() {
    let dir = scratch("keep-summary");
    std::fs::write(dir.join("summary.json"), "earlier results").unwrap();
    let d = dir.to_str().unwrap();
    let small = [
        "--run-dir",
        d,
        "--seeds",
        "1",
        "--q-min",
        "0",
        "--abort-rule",
        "max",
    ];
    let out = gridworld(&small);
    assert_refused(&out, &["already holds", "--overwrite"]);
    assert_eq!(
        std::fs::read_to_string(dir.join("summary.json")).unwrap(),
        "earlier results"
    );
    let out = gridworld(&[&small[..], &["--overwrite"]].concat());
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        std::fs::read_to_string(dir.join("summary.json"))
            .unwrap()
            .contains("\"entries\"")
    );
}

/// Whether `help` lists `flag` with a description: words after the flag on its line, or an
/// indented line under it that is not another flag.
fn explained(help: &str, flag: &str) -> bool {
    let lines: Vec<&str> = help.lines().collect();
    let Some(i) = lines.iter().position(|l| {
        let t = l.trim_start();
        t.starts_with(flag) && !t[flag.len()..].starts_with(|c: char| c.is_alphanumeric() || c == '-')
    }) else {
        return false;
    };
    let rest = lines[i].trim_start()[flag.len()..].trim_start();
    let rest = if rest.starts_with('<') {
        rest.split_once('>').map_or("", |(_, r)| r)
    } else {
        rest
    };
    let rest =
        rest.trim_start_matches(|c: char| c == '.' || c == '>' || c.is_uppercase() || c == '<' || c == ' ');
    let next = lines.get(i + 1).map_or("", |l| l.trim());
    rest.split_whitespace().count() >= 2 || (!next.is_empty() && !next.starts_with('-'))
}

#[test]
fn help_explains_every_flag() {
    let out = deploy(&["gridworld", "--help"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let help = stdout(&out);
    for flag in [
        "--layout",
        "--q-min",
        "--seeds",
        "--abort-rule",
        "--mode",
        "--run-dir",
        "--overwrite",
        "--seed",
        "--gamma",
        "--lr",
        "--eps-forward",
        "--eps-reset",
        "--ensemble",
        "--act-by",
        "--forward-init",
        "--reset-init",
        "--forward-steps",
        "--reset-steps",
        "--reset-attempts",
        "--hard-reset-rule",
        "--abort-record",
        "--no-shared-experience",
        "--solve-streak",
        "--max-env-steps",
        "--max-decisions",
        "--threads",
    ] {
        assert!(
            explained(&help, flag),
            "{flag} is missing or not explained:\n{help}"
        );
    }
    assert!(help.contains("Usage: deploy/lnt gridworld"), "{help}");
    let top = deploy(&["--help"]);
    assert!(top.status.success());
    for cmd in ["gridworld", "test", "bench", "render"] {
        assert!(stdout(&top).contains(cmd), "deploy/lnt --help lists {cmd}");
    }
    let unknown = deploy(&["fly"]);
    assert_eq!(unknown.status.code(), Some(2));
    assert!(stderr(&unknown).contains("unknown command 'fly'"));
}
