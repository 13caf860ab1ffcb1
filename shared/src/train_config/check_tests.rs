//! The fall check's options beyond the switch: each goes with the fall check when it is turned
//! off, and each bad value or missing companion is named.

use super::*;
use lnt_controller::FallBackup;

#[test]
fn the_fall_checks_options_follow_it_and_are_checked() {
    let pusher = super::tests::resolve_for(Preset::Quick, "pusher", Mode::Lnt);
    let set = |v: &[&str]| pusher.with_settings(&v.iter().map(|s| s.to_string()).collect::<Vec<_>>());
    // The fall agent's own discount, and the margin of its refusals, go with the checks too.
    let gamma = |c: &TrainConfig| c.fall_agent().map(|f| f.gamma);
    assert_eq!(gamma(&pusher), Some(pusher.reset.gamma));
    let shorter = set(&["lnt.fall_gamma=0.9", "lnt.reset_fall_margin=0.1"]).unwrap();
    assert_eq!(gamma(&shorter), Some(0.9));
    assert_eq!(
        shorter.reset.gamma, pusher.reset.gamma,
        "the reset agent keeps its own"
    );
    let plain = shorter
        .with_settings(&["lnt.fall_check=false".to_string()])
        .unwrap();
    assert_eq!((plain.lnt.fall_gamma, plain.lnt.reset_fall_margin), (None, None));
    for bad in ["lnt.fall_gamma=1.0", "lnt.fall_gamma=0"] {
        let e = pusher.with_settings(&[bad.to_string()]).unwrap_err();
        assert!(e.0.contains("fall_gamma"), "{bad}: {e}");
    }
    // The fall agent's backup over drawn actions is its own: the reset agent keeps one action.
    let draws = |c: &TrainConfig| c.fall_agent().map(|f| f.backup_draws);
    assert_eq!(draws(&pusher), Some(1));
    let best = set(&["lnt.fall_backup_draws=8"]).unwrap();
    assert_eq!((draws(&best), best.reset.backup_draws), (Some(8), 1));
    let best = best.with_settings(&["lnt.fall_updates=4".to_string()]).unwrap();
    assert_eq!(best.lnt.fall_updates, Some(4));
    let best = best
        .with_settings(&["lnt.fall_backup=reset-policy".to_string()])
        .unwrap();
    assert_eq!(best.lnt.fall_backup, FallBackup::ResetPolicy);
    let plain = best.with_settings(&["lnt.fall_check=false".to_string()]).unwrap();
    assert_eq!(
        (
            plain.lnt.fall_backup_draws,
            plain.lnt.fall_updates,
            plain.lnt.fall_backup
        ),
        (None, None, FallBackup::FallAgent)
    );
    let e = set(&["lnt.fall_check=false", "lnt.fall_backup=reset-policy"]).unwrap_err();
    assert!(e.0.contains("fall_backup"), "{e}");
    // Pusher's reset check waits 20k steps: the reset policy's actions until then.
    let first = set(&["lnt.fall_backup=reset-policy-first"]).unwrap();
    let by_reset = |steps| {
        first
            .lnt
            .fall_backup
            .by_reset_policy(steps, first.lnt.reset_check_grace_steps)
    };
    assert!(by_reset(19_999) && !by_reset(20_000));
    let e = set(&[
        "lnt.fall_backup=reset-policy-first",
        "lnt.reset_check_grace_steps=0",
    ])
    .unwrap_err();
    assert!(e.0.contains("reset-policy-first"), "{e}");
    for (bad, named) in [
        ("lnt.fall_backup_draws=0", "backup_draws"),
        ("lnt.fall_backup_draws=65", "backup_draws"),
        ("reset.backup_draws=0", "backup_draws"),
        ("lnt.fall_updates=0", "fall_updates"),
    ] {
        let e = pusher.with_settings(&[bad.to_string()]).unwrap_err();
        assert!(e.0.contains(named), "{bad}: {e}");
    }
    // The fall critics' weight in the reset actor's objective goes with the fall check.
    let weighed = set(&["lnt.reset_actor_fall_weight=100"]).unwrap();
    assert_eq!(weighed.lnt.reset_actor_fall_weight, Some(100.0));
    let hinged = weighed
        .with_settings(&["lnt.reset_actor_fall_hinge=true".to_string()])
        .unwrap();
    assert_eq!(hinged.lnt.reset_fall_threshold(), hinged.lnt.fall_q_min);
    let plain = hinged
        .with_settings(&["lnt.fall_check=false".to_string()])
        .unwrap();
    assert_eq!(
        (
            plain.lnt.reset_actor_fall_weight,
            plain.lnt.reset_actor_fall_hinge
        ),
        (None, false)
    );
    for (bad, named) in [
        (
            &["lnt.reset_actor_fall_weight=0"][..],
            "reset_actor_fall_weight must be a positive number",
        ),
        (&["lnt.reset_actor_fall_weight=-3"], "got -3"),
        (
            &["lnt.fall_check=false", "lnt.reset_actor_fall_weight=100"],
            "needs fall_check = true",
        ),
        (
            &["lnt.reset_actor_fall_weight=100", "reset.goal_relabel=0.5"],
            "drop reset.goal_relabel",
        ),
        (
            &["lnt.reset_actor_fall_hinge=true"],
            "set the weight or drop the hinge",
        ),
    ] {
        let e = set(bad).unwrap_err();
        assert!(e.0.contains(named), "{bad:?}: {e}");
    }
    // Teaching the reset agent its refused actions needs the zero rewards to stay zero.
    let taught = set(&["lnt.reset_refusal_record=zero-terminal"]).unwrap();
    assert_eq!(taught.lnt.reset_refusal_record, AbortRecord::ZeroTerminal);
    for rewrite in ["reset.success_reward=true", "reset.potential_shaping=10"] {
        let e = taught.with_settings(&[rewrite.to_string()]).unwrap_err();
        assert!(e.0.contains("reset_refusal_record"), "{rewrite}: {e}");
    }
    // A companion named against its switch is refused, by name.
    let e = set(&["lnt.fall_check=false", "lnt.reset_check_by=fall"]).unwrap_err();
    assert!(e.0.contains("reset_check_by"), "{e}");
    let e = set(&["lnt.fall_check=false", "lnt.fall_q_min=-0.3"]).unwrap_err();
    assert!(e.0.contains("fall_q_min -0.3"), "{e}");
}
