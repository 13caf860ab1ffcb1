//! The gridworld study end to end, on a few seeds, with loose bounds that still fail if early
//! aborts do nothing.

use lnt_tests::{bin, run, scratch, stderr};
use serde_json::Value;
use std::path::Path;

/// Runs a study into `dir` with the whitespace-separated flags `args`; returns its summary.
fn study(dir: &Path, args: &str) -> Value {
    let mut all = vec!["gridworld", "--run-dir", dir.to_str().unwrap(), "--overwrite"];
    all.extend(args.split_whitespace());
    let out = run(&bin("lnt-learner"), &all);
    assert!(out.status.success(), "the study failed: {}", stderr(&out));
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

fn entry<'a>(s: &'a Value, rule: &str, q_min: f64) -> &'a Value {
    s["entries"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["abort_rule"] == rule && (e["q_min"].as_f64().unwrap() - q_min).abs() < 1e-6)
        .unwrap_or_else(|| panic!("no entry for {rule} at {q_min}"))
}

fn num(e: &Value, key: &str) -> f64 {
    e[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} is not a number in {e}"))
}

#[test]
fn early_aborts_cut_hard_resets_on_the_absorbing_layout() {
    let dir = scratch("absorbing");
    let s = study(
        &dir,
        "--layout absorbing --seeds 6 --q-min 0,0.4 --abort-rule max",
    );
    let (lo, hi) = (entry(&s, "max", 0.0), entry(&s, "max", 0.4));
    assert_eq!(num(lo, "early_aborts_median"), 0.0, "Q_min = 0 never aborts");
    assert!(num(hi, "early_aborts_median") > 0.0);
    assert!(num(hi, "solved_fraction") >= 0.8, "{hi}");
    let (h0, h4) = (num(lo, "hard_resets_median"), num(hi, "hard_resets_median"));
    assert!(
        h4 <= 0.6 * h0,
        "Q_min 0.4 should cut hard resets by 40% or more: {h0} -> {h4}"
    );
    let (s0, s4) = (num(lo, "steps_to_solve_median"), num(hi, "steps_to_solve_median"));
    assert!(
        s4 <= 1.5 * s0,
        "steps to solve should not grow much: {s0} -> {s4}"
    );
    let cut = num(&s["comparison"][0], "hard_resets_cut");
    assert!((cut - (1.0 - h4 / h0)).abs() < 1e-9);
    for file in ["early_aborts.png", "q_min.png"] {
        let bytes = std::fs::read(dir.join(file)).unwrap();
        assert!(bytes.starts_with(b"\x89PNG"), "{file} is a PNG");
    }
    assert!(
        std::fs::read_to_string(dir.join("config.toml"))
            .unwrap()
            .contains("solve_streak")
    );
}

#[test]
fn aborts_steer_the_forward_policy_to_the_reversible_goal() {
    let dir = scratch("two-goals");
    let s = study(
        &dir,
        "--layout two-goals --seeds 6 --q-min 0,0.4 --abort-rule max",
    );
    let (lo, hi) = (entry(&s, "max", 0.0), entry(&s, "max", 0.4));
    assert!(num(hi, "reversible_goal_fraction") >= 0.6, "{hi}");
    assert!(
        num(lo, "reversible_goal_fraction") <= 0.4,
        "without aborts A, the nearer goal, wins: {lo}"
    );
    let runs = hi["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 6);
    let cell_aborts: f64 = hi["abort_counts_mean"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|r| r.as_array().unwrap())
        .map(|v| v.as_f64().unwrap())
        .sum();
    assert!(cell_aborts > 0.0);
}

#[test]
fn the_same_seed_gives_the_same_study() {
    let args = "--layout two-goals --seeds 3 --q-min 0.2 --abort-rule max,min --seed";

    let a = study(&scratch("same-a"), &format!("{args} 7"));
    let b = study(&scratch("same-b"), &format!("{args} 7"));
    assert_eq!(a["entries"], b["entries"]);
    let c = study(&scratch("same-c"), &format!("{args} 8"));
    assert_ne!(a["entries"], c["entries"], "another root seed gives other runs");
}

#[test]
fn status_quo_and_forward_only_modes() {
    let sq = study(
        &scratch("status-quo"),
        "--mode status-quo --seeds 3 --q-min 0.4 --abort-rule max",
    );
    for r in entry(&sq, "max", 0.4)["runs"].as_array().unwrap() {
        assert_eq!(r["early_aborts"], 0, "the episodic learner never aborts");
        assert_eq!(
            r["hard_resets"], r["status_quo_hard_resets"],
            "one hard reset per episode: {r}"
        );
        assert!(r["hard_resets"].as_u64().unwrap() > 0);
    }
    let fo = study(
        &scratch("forward-only"),
        "--mode forward-only --seeds 3 --q-min 0.4 --abort-rule max",
    );
    for r in entry(&fo, "max", 0.4)["runs"].as_array().unwrap() {
        assert_eq!(r["hard_resets"], 0, "forward-only never resets: {r}");
    }
}
