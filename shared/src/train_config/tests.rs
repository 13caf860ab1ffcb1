use super::*;
use crate::ddpg_config::LrDecay;
use lnt_controller::{ResetCheckBy, ResetRefusal};

#[test]
fn presets_resolve_to_valid_configs_that_survive_a_round_trip() {
    for preset in [Preset::Quick, Preset::Paper] {
        let c = TrainConfig::resolve(preset, &Overrides::default(), "t").unwrap();
        assert_eq!(c.run.env, DEFAULT_ENV);
        assert_eq!(c.lnt.forward_steps, 100, "the pusher's episode length");
        assert_eq!(c.lnt.reset_reward_min, 0.7);
        let back: TrainConfig = toml::from_str(&c.to_toml()).unwrap();
        assert_eq!(back, c);
    }
    let paper = TrainConfig::resolve(Preset::Paper, &Overrides::default(), "t").unwrap();
    assert_eq!(
        (paper.reset.critics, paper.lnt.q_min, paper.lnt.abort_rule),
        (20, 10.0, AbortRule::Min)
    );
    assert_eq!(
        (paper.forward.td_target, paper.forward.policy_delay),
        (TdTarget::Own, 1)
    );
    let quick = TrainConfig::resolve(Preset::Quick, &Overrides::default(), "t").unwrap();
    assert_eq!(
        (quick.forward.td_target, quick.forward.policy_delay),
        (TdTarget::Min, 2)
    );
    assert_eq!(
        quick.reset.td_target,
        TdTarget::Own,
        "the ensemble's critics stay independent"
    );
    assert_eq!(
        (quick.forward.lr_decay, quick.reset.lr_decay),
        (LrDecay::Constant, LrDecay::Constant)
    );
}

#[test]
fn overrides_apply_and_bad_values_are_named() {
    let o = Overrides {
        env: Some("cliff_cheetah".into()),
        ensemble: Some(7),
        q_min: Some(20.0),
        steps: Some(5_000),
        ..Overrides::default()
    };
    let c = TrainConfig::resolve(Preset::Quick, &o, "t").unwrap();
    assert_eq!(
        (c.reset.critics, c.lnt.q_min, c.run.steps, c.lnt.forward_steps),
        (7, 20.0, 5_000, 500)
    );
    let cup = TrainConfig::resolve(
        Preset::Quick,
        &Overrides {
            env: Some("ball_in_cup".into()),
            ..Overrides::default()
        },
        "t",
    )
    .unwrap();
    assert!(
        matches!(cup.forward.noise, NoiseKind::OrnsteinUhlenbeck { sigma, .. } if sigma == 0.5),
        "ball in cup's forward agent explores with the swing it needs"
    );
    assert_eq!(
        (cup.reset.noise, c.forward.noise),
        (NoiseKind::kim(), NoiseKind::kim())
    );
    let bad = |o: Overrides, needle: &str| {
        let e = TrainConfig::resolve(Preset::Quick, &o, "t").unwrap_err();
        assert!(e.0.contains(needle), "{e}");
    };
    bad(
        Overrides {
            env: Some("hopper".into()),
            ..Overrides::default()
        },
        "unknown task 'hopper'",
    );
    bad(
        Overrides {
            steps: Some(0),
            ..Overrides::default()
        },
        "steps",
    );
    bad(
        Overrides {
            seed: Some(i64::MAX as u64 + 1),
            ..Overrides::default()
        },
        "seed must be at most 9223372036854775807",
    );
    let top = Overrides {
        seed: Some(i64::MAX as u64),
        ..Overrides::default()
    };
    let top = TrainConfig::resolve(Preset::Quick, &top, "t").unwrap();
    assert_eq!(toml::from_str::<TrainConfig>(&top.to_toml()).unwrap(), top);
    bad(
        Overrides {
            actors: Some(0),
            ..Overrides::default()
        },
        "actors",
    );
    bad(
        Overrides {
            ensemble: Some(0),
            ..Overrides::default()
        },
        "reset agent: critics",
    );
    bad(
        Overrides {
            q_min: Some(f32::NAN),
            ..Overrides::default()
        },
        "q_min",
    );
    bad(
        Overrides {
            inline: true,
            manual_resets: true,
            ..Overrides::default()
        },
        "manual resets",
    );
    assert!(TrainConfig::resolve(Preset::Quick, &Overrides::default(), "Bad Name").is_err());
}

#[test]
fn settings_reach_any_field_and_are_checked() {
    let c = TrainConfig::resolve(Preset::Quick, &Overrides::default(), "t").unwrap();
    let set = |v: &[&str]| c.with_settings(&v.iter().map(|s| s.to_string()).collect::<Vec<_>>());
    let d = set(&[
        "reset.tau=0.005",
        "lnt.q_min=20",
        "learner.cadence=active",
        "task.episode_steps=50",
    ])
    .unwrap();
    assert_eq!(
        (d.reset.tau, d.lnt.q_min, d.task.episode_steps),
        (0.005, 20.0, Some(50))
    );
    assert_eq!(d.learner.cadence, Cadence::Active);
    let relu = set(&["forward.activation=relu", "forward.random_warmup=true"]).unwrap();
    assert_eq!(relu.forward.activation, lnt_nn::Activation::Relu);
    assert!(relu.forward.random_warmup && !relu.reset.random_warmup);
    assert_ne!(relu.snapshot_layout(4, 2).hash(), c.snapshot_layout(4, 2).hash());
    let e = set(&["reset.activation=relu"]).unwrap_err().0;
    assert!(e.contains("reset agent: activation must be tanh"), "{e}");
    let first = set(&["forward.critic_action_at=layer1"]).unwrap();
    assert_ne!(first.snapshot_layout(4, 2).hash(), c.snapshot_layout(4, 2).hash());
    assert!(
        set(&["reset.critic_action_at=layer1"])
            .unwrap_err()
            .0
            .contains("reset agent")
    );
    let shifted = set(&["forward.reward_shift=0.25", "forward.reward_scale=20"]).unwrap();
    let (lo, hi) = shifted.forward.td_range();
    assert!((lo + 500.0).abs() < 0.1 && (hi - 1500.0).abs() < 0.1, "{lo} {hi}");
    assert!((shifted.forward.learned_reward(0.25 + 0.05) - 1.0).abs() < 1e-5);
    assert!(
        set(&["forward.reward_scale=0"])
            .unwrap_err()
            .0
            .contains("reward_scale")
    );
    assert!(
        set(&["reset.reward_shift=0.25"])
            .unwrap_err()
            .0
            .contains("reward_shift")
    );
    assert!(
        set(&["forward.activation=sigmoid"])
            .unwrap_err()
            .0
            .contains("sigmoid")
    );
    assert!(set(&["reset.taw=0.1"]).unwrap_err().0.contains("taw"));
    assert!(set(&["nope.tau=0.1"]).unwrap_err().0.contains("nope"));
    assert!(set(&["reset.tau"]).unwrap_err().0.contains("KEY=VALUE"));
    assert!(
        set(&["reset.tau=2.0"]).unwrap_err().0.contains("tau"),
        "checked after setting"
    );
    let wrong = set(&["lnt.q_min=20", "reset.critics=many"]).unwrap_err();
    assert!(
        wrong.0.contains("reset.critics=many"),
        "the setting is named: {wrong}"
    );
    let section = set(&["forward=1"]).unwrap_err();
    assert!(section.0.contains("is a section"), "{section}");
    for flagged in ["run.inline=false", "run.preset=\"paper\"", "run.env=\"pusher\""] {
        let e = set(&[flagged]).unwrap_err();
        assert!(e.0.contains("set by its flags"), "{flagged}: {e}");
    }
    assert_eq!(set(&["run.name=\"other\""]).unwrap().run.name, "other");
    let slack = set(&["learner.step_slack=0"]).unwrap_err();
    assert!(slack.0.contains("step_slack"), "{slack}");
    for (bad, name) in [
        ("learner.checkpoint_every_s=0", "checkpoint_every_s"),
        ("lnt.reset_reward_min=1.0", "reset_reward_min"),
        ("lnt.reset_reward_min=-0.5", "reset_reward_min"),
    ] {
        let e = set(&[bad]).unwrap_err();
        assert!(e.0.contains(name), "{bad}: {e}");
    }
    let unreachable = set(&["lnt.q_min=101"]).unwrap_err();
    assert!(unreachable.0.contains("can never be met"), "{unreachable}");
    assert!(set(&["lnt.q_min=99.5"]).is_ok());
    let checks = [
        "lnt.fall_check=true",
        "lnt.reset_check=true",
        "lnt.reset_check_by=fall",
    ];
    let by_fall = set(&checks).unwrap();
    assert_eq!(by_fall.lnt.reset_check_by, lnt_controller::ResetCheckBy::Fall);
    let back: TrainConfig = toml::from_str(&by_fall.to_toml()).unwrap();
    assert_eq!(back.lnt.reset_check_by, lnt_controller::ResetCheckBy::Fall);
    let alone = set(&["lnt.fall_check=false", checks[1], checks[2]]).unwrap_err();
    assert!(alone.0.contains("fall_check = true"), "{alone}");
    let huge = set(&["reset.hidden1=10000000"]).unwrap_err();
    assert!(
        huge.0.contains("GB of memory") && huge.0.contains("reset agent"),
        "{huge}"
    );
}

#[test]
fn unknown_fields_in_a_config_file_are_refused() {
    let c = TrainConfig::resolve(Preset::Quick, &Overrides::default(), "t").unwrap();
    let text = c
        .to_toml()
        .replace("[learner]", "[learner]\nupdate_per_step = 2.0");
    let e = toml::from_str::<TrainConfig>(&text).unwrap_err().to_string();
    assert!(e.contains("update_per_step"), "{e}");
}

#[test]
fn reset_only_trains_and_evaluates_the_reset_policy_from_away() {
    let peg = |mode| Overrides {
        env: Some(lnt_envs::peg_insertion::NAME.into()),
        mode: Some(mode),
        ..Overrides::default()
    };
    let c = TrainConfig::resolve(Preset::Quick, &peg(Mode::ResetOnly), "t").unwrap();
    assert_eq!(
        (c.task.start, c.learner.eval_policy),
        (Some(Start::Away), EvalPolicy::Reset)
    );
    assert_eq!(c.eval_task().start, Some(Start::Away));
    let back: TrainConfig = toml::from_str(&c.to_toml()).unwrap();
    assert_eq!(back, c);
    let err = c
        .with_settings(&["task.start=\"initial\"".into()])
        .unwrap_err()
        .to_string();
    assert!(err.contains("reset-only") && err.contains("away"), "{err}");
    // LNT may evaluate its reset policy from away while it trains from the initial states.
    let lnt = TrainConfig::resolve(Preset::Quick, &peg(Mode::Lnt), "t").unwrap();
    assert_eq!(
        (lnt.task.start, lnt.learner.eval_policy),
        (None, EvalPolicy::Forward)
    );
    let lnt = lnt
        .with_settings(&["learner.eval_policy=\"reset\"".into()])
        .unwrap();
    assert_eq!((lnt.task.start, lnt.eval_task().start), (None, Some(Start::Away)));
    let sq = TrainConfig::resolve(Preset::Quick, &peg(Mode::StatusQuo), "t").unwrap();
    let err = sq
        .with_settings(&["learner.eval_policy=\"reset\"".into()])
        .unwrap_err()
        .to_string();
    assert!(err.contains("status-quo"), "{err}");
    let pusher = Overrides {
        mode: Some(Mode::ResetOnly),
        ..Overrides::default()
    };
    let err = TrainConfig::resolve(Preset::Quick, &pusher, "t")
        .unwrap_err()
        .to_string();
    assert!(err.contains("away") && err.contains("peg_insertion"), "{err}");
    // A config written before eval_policy existed still reads, as the forward evaluation.
    let old = TrainConfig::resolve(Preset::Quick, &Overrides::default(), "t").unwrap();
    let text = old.to_toml().replace("eval_policy = \"forward\"\n", "");
    assert!(!text.contains("eval_policy"));
    assert_eq!(toml::from_str::<TrainConfig>(&text).unwrap(), old);
}

#[test]
fn the_reset_agents_own_options_are_refused_for_the_forward_agent() {
    let mut c = TrainConfig::resolve(Preset::Quick, &Overrides::default(), "t").unwrap();
    c.reset.success_reward = true;
    assert!(
        c.validate().is_ok(),
        "the reset agent may learn on reaching S_reset"
    );
    c.forward.success_reward = true;
    let e = c.validate().unwrap_err();
    assert!(e.0.contains("forward agent: success_reward"), "{e}");
    c.forward.success_reward = false;
    c.reset.irreversible_terminal = true;
    assert!(
        c.validate().is_ok(),
        "the reset agent may stop at irreversible states"
    );
    c.forward.irreversible_terminal = true;
    let e = c.validate().unwrap_err();
    assert!(e.0.contains("forward agent: irreversible_terminal"), "{e}");
}

/// The configuration of `preset` for `env` in `mode`, the other flags at their defaults.
pub(super) fn resolve_for(preset: Preset, env: &str, mode: Mode) -> TrainConfig {
    let o = Overrides {
        env: Some(env.into()),
        mode: Some(mode),
        ..Overrides::default()
    };
    TrainConfig::resolve(preset, &o, "t").unwrap()
}

#[test]
fn cliff_cheetahs_reset_agent_updates_once_per_env_step_where_it_learns() {
    let scale = |preset, env: &str, mode| {
        let c = resolve_for(preset, env, mode);
        c.learner.updates_per_step * c.reset.update_scale
    };
    assert_eq!(scale(Preset::Quick, "cliff_cheetah", Mode::Lnt), 1.0);
    assert_eq!(scale(Preset::Paper, "cliff_cheetah", Mode::Lnt), 1.0);
    assert_eq!(scale(Preset::Quick, "pusher", Mode::Lnt), 0.5);
    assert_eq!(scale(Preset::Quick, "cliff_walker", Mode::Lnt), 0.5);
    // The status quo trains no reset agent: its value stays the plain default.
    let sq = Overrides {
        env: Some("cliff_cheetah".into()),
        mode: Some(Mode::StatusQuo),
        ..Overrides::default()
    };
    let c = TrainConfig::resolve(Preset::Quick, &sq, "t").unwrap();
    assert_eq!(c.reset.update_scale, 1.0);
}

#[test]
fn pushers_quick_lnt_runs_check_with_fall_critics_and_turning_the_check_off_gives_the_papers() {
    let resolve = resolve_for;
    let checks = |c: &TrainConfig| {
        let l = &c.lnt;
        (
            l.fall_check,
            l.reset_check,
            l.reset_check_by,
            l.reset_check_grace_steps,
            l.fall_q_min,
        )
    };
    let off = LntConfig::default();
    let papers = (false, false, ResetCheckBy::Both, 0, off.fall_q_min);
    let pusher = resolve(Preset::Quick, "pusher", Mode::Lnt);
    let grace = FALL_RESET_CHECK_GRACE_STEPS;
    assert_eq!(
        checks(&pusher),
        (true, true, ResetCheckBy::Fall, grace, FALL_Q_MIN)
    );
    assert!(pusher.fall_agent().is_some());
    // The paper's check everywhere else: the paper preset, the other modes, the other tasks.
    assert_eq!(checks(&resolve(Preset::Paper, "pusher", Mode::Lnt)), papers);
    assert_eq!(checks(&resolve(Preset::Quick, "pusher", Mode::StatusQuo)), papers);
    for env in ["cliff_cheetah", "cliff_walker", "ball_in_cup", "peg_insertion"] {
        assert_eq!(checks(&resolve(Preset::Quick, env, Mode::Lnt)), papers, "{env}");
    }
    let set = |v: &[&str]| pusher.with_settings(&v.iter().map(|s| s.to_string()).collect::<Vec<_>>());
    // Turned off alone, the fall check takes its reset check and its threshold with it, and
    // nothing else moves.
    let plain = set(&["lnt.fall_check=false"]).unwrap();
    let mut expect = pusher.clone();
    expect.lnt = LntConfig {
        fall_check: false,
        reset_check: false,
        reset_check_by: ResetCheckBy::Both,
        reset_check_grace_steps: 0,
        fall_q_min: off.fall_q_min,
        ..pusher.lnt.clone()
    };
    assert_eq!(plain, expect);
    // What is named stays: the reset check by the reset critics, from 5000 steps.
    let kept = set(&[
        "lnt.fall_check=false",
        "lnt.reset_check=true",
        "lnt.reset_check_grace_steps=5000",
    ])
    .unwrap();
    assert_eq!(
        checks(&kept),
        (false, true, ResetCheckBy::Both, 5000, off.fall_q_min)
    );
    // The reset check off, the fall critics still judge the forward actions.
    let forward_only = set(&["lnt.reset_check=false"]).unwrap();
    assert_eq!(
        checks(&forward_only),
        (true, false, ResetCheckBy::Both, 0, FALL_Q_MIN)
    );
    // The fall policy for refused reset actions goes with the checks too.
    let recovering = set(&["lnt.reset_refusal=fall-policy"]).unwrap();
    assert_eq!(recovering.lnt.reset_refusal, ResetRefusal::FallPolicy);
    for switch in ["lnt.fall_check=false", "lnt.reset_check=false"] {
        let plain = recovering.with_settings(&[switch.to_string()]).unwrap();
        assert_eq!(plain.lnt.reset_refusal, ResetRefusal::HardReset, "{switch}");
    }
}

#[test]
fn the_keys_of_the_setting_flags_are_where_resolve_puts_their_values() {
    let o = Overrides {
        q_min: Some(17.5),
        ensemble: Some(3),
        abort_rule: Some(AbortRule::Mean),
        reset_attempts: Some(6),
        ..Overrides::default()
    };
    let c = TrainConfig::resolve(Preset::Quick, &o, "t").unwrap();
    let table: toml::Table = toml::from_str(&c.to_toml()).unwrap();
    let keys = o.setting_keys();
    assert_eq!(keys.len(), 4, "{keys:?}");
    let values: Vec<String> = keys
        .iter()
        .map(|k| {
            let (section, key) = k.split_once('.').unwrap();
            table[section][key].to_string()
        })
        .collect();
    assert_eq!(values, ["17.5", "3", "\"mean\"", "6"], "{keys:?}");
    assert!(Overrides::default().setting_keys().is_empty());
    let seed_only = Overrides {
        seed: Some(4),
        ..Overrides::default()
    };
    assert!(seed_only.setting_keys().is_empty(), "a seed is no setting");
}
