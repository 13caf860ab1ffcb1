use super::*;
use crate::experiment::catalog::select;

#[test]
fn fnv1a_matches_its_reference_values() {
    assert_eq!(fnv1a(""), 0xcbf2_9ce4_8422_2325);
    assert_eq!(fnv1a("a"), 0xaf63_dc4c_8601_ec8c);
    assert_eq!(fnv1a("foobar"), 0x8594_4171_f739_67e8);
}

#[test]
fn runs_that_resolve_alike_are_shared_and_seeds_differ() {
    let e = select(&["fig7".into(), "fig8".into(), "fig13".into()]).unwrap();
    let runs = plan(&e, Some(2), Some(5000)).unwrap();
    // fig7: 2 tasks × 3 Q_min; fig8 adds N = 2 and 4 (N = 1 is Q_min 10); fig13 is fig7's.
    assert_eq!(runs.len(), (6 + 4) * 2);
    let shared = runs.iter().filter(|r| r.used_by.len() == 3).count();
    assert_eq!(shared, 2 * 2, "Q_min 10 = N 1 on both tasks and both seeds");
    let mut keys: Vec<_> = runs.iter().map(|r| r.key.clone()).collect();
    keys.sort();
    keys.dedup();
    assert_eq!(keys.len(), runs.len());
    let r = &runs[0];
    assert!(r.command().starts_with(
        "deploy/lnt train --env pusher --mode lnt --q-min 10 --set lnt.fall_check=false --steps 5000 --seed 0"
    ));
}

#[test]
fn studies_share_the_figures_runs_where_their_settings_are_the_papers() {
    let e = select(&[
        "fig6".into(),
        "study-shaping".into(),
        "study-cheetah-reset".into(),
        "study-q-min".into(),
        "study-reset-ensemble".into(),
        "study-reset-noise".into(),
        "study-reset-updates".into(),
        "study-reset-success".into(),
        "study-cheetah-reset-updates".into(),
    ])
    .unwrap();
    let runs = plan(&e, Some(1), Some(5000)).unwrap();
    let used_by = |label_end: &str| -> Vec<&str> {
        let r = runs.iter().find(|r| r.label.ends_with(label_end)).unwrap();
        r.used_by.clone()
    };
    // Cliff cheetah's defaults are Q_min 80 and a reset update rate of 2: fig6's LNT run is
    // study-cheetah-reset-updates' x2 arm, its x1 arm study-q-min's Q_min 80; the option
    // studies keep Q_min 10 and the rate 1 and share that run among themselves.
    assert_eq!(
        used_by("fig6 cliff_cheetah LNT seed 0"),
        ["fig6", "study-cheetah-reset-updates"]
    );
    assert_eq!(
        used_by("study-q-min cliff_cheetah Q_min 80 seed 0"),
        ["study-q-min", "study-cheetah-reset-updates"]
    );
    assert_eq!(
        used_by("study-cheetah-reset cliff_cheetah LNT seed 0"),
        [
            "study-cheetah-reset",
            "study-q-min",
            "study-reset-ensemble",
            "study-reset-noise",
            "study-reset-updates",
            "study-reset-success"
        ],
        "the option studies ran at Q_min 10"
    );
    // Pusher's default is the fall check, which the option studies ran without: fig6's LNT
    // run is its own, and the studies' share the paper's check (w 0 is shaping's default).
    assert_eq!(used_by("fig6 pusher LNT seed 0"), ["fig6"]);
    assert_eq!(
        used_by("study-shaping pusher w 0 seed 0"),
        [
            "study-shaping",
            "study-q-min",
            "study-reset-ensemble",
            "study-reset-noise",
            "study-reset-updates",
            "study-reset-success"
        ]
    );
    assert_eq!(
        used_by("fig6 cliff_cheetah status quo seed 0"),
        [
            "fig6",
            "study-cheetah-reset",
            "study-q-min",
            "study-reset-ensemble",
            "study-reset-noise",
            "study-reset-updates",
            "study-reset-success",
            "study-cheetah-reset-updates"
        ]
    );
    assert_eq!(used_by("study-shaping pusher w 30 seed 0"), ["study-shaping"]);
    // fig6: 6 cells; study-shaping adds w 30 and 100 on 2 tasks; the cheetah study 2 arms
    // and its LNT at Q_min 10; the Q_min study 40 on cheetah, walker and pusher; the ensemble
    // study one arm on 2 tasks; the noise, update and success-reward studies one arm each on
    // 3 tasks; study-q-min's 80 on cheetah, no longer fig6's run; the studies' pusher LNT with
    // the paper's check, no longer fig6's run either.
    assert_eq!(runs.len(), 6 + 4 + 3 + 3 + 2 + 3 + 3 + 3 + 1 + 1);
}

#[test]
fn a_key_ignores_the_run_name_and_the_order_of_settings() {
    let flags: Vec<String> = ["--env", "pusher", "--seed", "3", "--inline"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let parsed =
        TrainFlags::try_parse_from(std::iter::once("train".to_string()).chain(flags.iter().cloned()))
            .unwrap();
    let mut a = train::run_dir::resolve_named(&parsed.args, "a").unwrap();
    let b = train::run_dir::resolve_named(&parsed.args, "b").unwrap();
    assert_eq!(config_key(&a), config_key(&b));
    assert_eq!(config_key(&a), train_key(&flags).unwrap());
    a.learner.checkpoint_every_s += 17;
    assert_eq!(
        config_key(&a),
        config_key(&b),
        "how often a run writes its checkpoint"
    );
    a.run.seed = 4;
    assert_ne!(config_key(&a), config_key(&b));
}

/// The key of a training run with `flags`.
fn key_of(flags: &[&str]) -> String {
    let flags: Vec<String> = flags.iter().map(|s| s.to_string()).collect();
    train_key(&flags).unwrap()
}

#[test]
fn a_new_setting_at_its_neutral_default_keeps_the_stored_runs_keys() {
    // Pusher's LNT run of seed 0 with the paper's check (fig8's N = 2, fig6's before pusher's
    // default became the fall check), as stored in docs/experiments/runs: a setting added
    // without its KEY_NEUTRAL entry would give every stored run a new key, and the runner
    // would train them all again.
    let flags = [
        "--env",
        "pusher",
        "--mode",
        "lnt",
        "--reset-attempts",
        "2",
        "--steps",
        "60000",
        "--seed",
        "0",
        "--inline",
    ];
    let papers = [&flags[..], &["--set", "lnt.fall_check=false"]].concat();
    assert_eq!(key_of(&papers), "d264b3adc0e6482d");
    // At pusher's defaults: study-fall-check's arm with the fall critics alone from 20k steps,
    // and study-fall-q-min's -0.2.
    assert_eq!(key_of(&flags), "28f8d193291954e3");
    let half = [&flags[..], &["--set", "lnt.fall_q_min=-0.5"]].concat();
    assert_eq!(key_of(&half), "d2bf0b81557b39b3");
}

#[test]
fn cliff_cheetahs_defaults_find_their_stored_runs() {
    // Fig. 6's cliff cheetah arms, as stored in docs/experiments/runs: the LNT run at the
    // task's defaults (Q_min 80, reset.update_scale 2) is the run of
    // study-cheetah-reset-updates, the one at the reset update rate 1 that of study-q-min's
    // `--q-min 80`, and the status quo, which has neither an abort check nor a reset agent,
    // keeps the key it had when every task's defaults were those of pusher.
    let key = |flags: &[&str]| {
        let cheetah = [
            "--env",
            "cliff_cheetah",
            "--steps",
            "150000",
            "--seed",
            "0",
            "--inline",
        ];
        key_of(&[&cheetah[..], flags].concat())
    };
    let fig6_lnt = ["--mode", "lnt", "--reset-attempts", "2"];
    let at = |extra: &[&str]| key(&[&fig6_lnt[..], extra].concat());
    // At the task's default reset update rate, the runs of study-cheetah-reset-updates.
    assert_eq!(key(&fig6_lnt), "d6b240368e1ab477");
    assert_eq!(at(&["--set", "reset.update_scale=2"]), "d6b240368e1ab477");
    assert_eq!(
        at(&["--q-min", "80", "--set", "reset.update_scale=1"]),
        "0cc7b6818b1e4fbd"
    );
    assert_eq!(
        at(&["--q-min", "10", "--set", "reset.update_scale=1"]),
        "ef4cb1747b110d5a"
    );
    assert_eq!(key(&["--mode", "status-quo"]), "73490e133b909e2d");
}

#[test]
fn a_bad_cell_is_refused_by_name() {
    let err = train_key(&["--env".into(), "nowhere".into()]).unwrap_err();
    assert!(matches!(err, Failure::Input(_)), "{err:?}");
}

#[test]
fn rates_come_from_the_same_task_mode_and_ensemble() {
    let stored = vec![
        ("pusher".to_string(), "lnt/".to_string(), 300.0),
        ("pusher".to_string(), "lnt/".to_string(), 320.0),
        ("pusher".to_string(), "lnt/20".to_string(), 100.0),
        ("pusher".to_string(), "status-quo/".to_string(), 900.0),
    ];
    assert_eq!(
        expected_rate("pusher", &["--mode".into(), "status-quo".into()], &stored),
        900.0
    );
    assert_eq!(expected_rate("pusher", &[], &stored), 320.0);
    assert_eq!(
        expected_rate("pusher", &["--ensemble".into(), "20".into()], &stored),
        100.0
    );
    assert_eq!(
        expected_rate("pusher", &["--ensemble".into(), "1".into()], &stored),
        320.0,
        "no run with one critic: the median of the task's"
    );
    assert_eq!(expected_rate("cliff_walker", &[], &stored), 250.0);
}
