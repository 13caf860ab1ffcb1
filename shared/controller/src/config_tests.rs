use super::*;

#[test]
fn rules_fold_the_ensemble() {
    let q = [0.2, 0.5, 0.8];
    assert_eq!(AbortRule::Max.fold(&q), 0.8);
    assert_eq!(AbortRule::Min.fold(&q), 0.2);
    assert!((AbortRule::Mean.fold(&q) - 0.5).abs() < 1e-6);
    assert_eq!(AbortRule::None.fold(&q), f32::INFINITY);
    assert_eq!(AbortRule::Min.fold(&[]), f32::INFINITY);
    assert!(AbortRule::Max.fold(&[0.3, f32::NAN]).is_nan());
    assert_eq!(AbortRule::None.fold(&[f32::NAN]), f32::INFINITY);
    assert_eq!(
        AbortRule::Min.approves(&q, 0.2),
        (true, 0.2),
        "Q_min itself is approved"
    );
    assert!(!AbortRule::Min.approves(&q, 0.3).0);
    assert!(
        !AbortRule::Max.approves(&[f32::NAN], -1.0).0,
        "NaN is never an approval"
    );
}

#[test]
fn rules_parse_by_name() {
    for r in [AbortRule::None, AbortRule::Max, AbortRule::Mean, AbortRule::Min] {
        assert_eq!(r.name().parse::<AbortRule>(), Ok(r));
    }
    assert_eq!("optimistic".parse::<AbortRule>(), Ok(AbortRule::Max));
    let e = "median".parse::<AbortRule>().unwrap_err();
    assert!(e.contains("median"), "{e}");
    for m in [Mode::Lnt, Mode::StatusQuo, Mode::ForwardOnly, Mode::ResetOnly] {
        assert_eq!(m.name().parse::<Mode>(), Ok(m));
    }
    assert!("episodic".parse::<Mode>().unwrap_err().contains("episodic"));
    assert_eq!(
        "back-to-back".parse::<HardResetRule>(),
        Ok(HardResetRule::BackToBack)
    );
    assert_eq!("nothing".parse::<AbortRecord>(), Ok(AbortRecord::Nothing));
}

#[test]
fn validation_names_the_field() {
    assert!(LntConfig::default().validate().is_ok());
    let bad = |f: fn(&mut LntConfig), name: &str| {
        let mut c = LntConfig::default();
        f(&mut c);
        let e = c.validate().unwrap_err().0;
        assert!(e.contains(name), "{e}");
    };
    bad(|c| c.forward_steps = 0, "forward_steps");
    bad(|c| c.reset_steps = 0, "reset_steps");
    bad(|c| c.reset_attempts = 0, "reset_attempts");
    bad(|c| c.q_min = f32::NAN, "q_min");
    bad(|c| c.reset_reward_min = f32::INFINITY, "reset_reward_min");
    bad(|c| c.reset_reward_min = f32::NAN, "reset_reward_min");
    bad(|c| c.reset_reward_min = 1.0, "reset_reward_min");
    bad(|c| c.reset_reward_min = -0.1, "reset_reward_min");
}
