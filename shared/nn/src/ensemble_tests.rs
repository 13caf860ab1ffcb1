//! Tests of the batch-1 ensemble: int8 values within their margins, abort decisions equal to
//! f32, and the value offset.

use super::*;
use lnt_seeding as seeding;
use rand::Rng as _;

/// An arena with weights uniform in `±scale/√fan_in`, biases in `±0.5`.
fn random_arena(layout: &AgentLayout, scale: f32, seed: u64) -> Vec<f32> {
    let mut rng = seeding::rng(seed, &["test", "arena"], 0);
    let mut p = vec![0.0f32; layout.len()];
    for k in 0..layout.critics {
        let at = layout.critic_offset(k);
        for l in &layout.critic.layers {
            let w = scale / (l.inputs as f32).sqrt();
            for i in l.weight_range() {
                p[at + i] = rng.random_range(-w..w);
            }
            for i in l.bias_range() {
                p[at + i] = rng.random_range(-0.5..0.5);
            }
        }
    }
    p
}

#[test]
fn int8_values_stay_within_the_margin_and_decisions_equal_f32() {
    let dims = NetDims::paper(20, 6);
    let layout = AgentLayout::new(dims, 5);
    let mut rng = seeding::rng(3, &["test", "inputs"], 0);
    let (mut fast, mut exact) = (Vec::new(), Vec::new());
    let mut worst_ratio = 0.0f64;
    // Scale 1 is like a fresh network; 4 and 12 are like trained ones with large weights.
    for (seed, scale) in [(1, 1.0), (2, 4.0), (3, 12.0)] {
        let p = random_arena(&layout, scale, seed);
        let mut ens = QEnsemble::new(&layout, &p);
        let mut par = QEnsemble::new(&layout, &p);
        par.set_parallel(true);
        let mut per_scale = 0.0f64;
        for _ in 0..200 {
            let obs: Vec<f32> = (0..dims.obs).map(|_| rng.random_range(-3.0..3.0)).collect();
            let act: Vec<f32> = (0..dims.act).map(|_| rng.random_range(-1.0..1.0)).collect();
            let bound = ens.q_values_fast(&obs, &act, &mut fast);
            ens.q_values_exact(&obs, &act, &mut exact);
            let mut again = Vec::new();
            assert_eq!(par.q_values_fast(&obs, &act, &mut again), bound);
            assert_eq!(again, fast);
            par.q_values_exact(&obs, &act, &mut again);
            assert_eq!(again, exact);
            for (f, e) in fast.iter().zip(&exact) {
                let err = f64::from((f - e).abs());
                assert!(err <= f64::from(bound), "|{f} - {e}| > {bound}");
                worst_ratio = worst_ratio.max(err / f64::from(bound));
                per_scale = per_scale.max(err / f64::from(bound));
            }
            for rule in [AbortRule::Min, AbortRule::Mean, AbortRule::Max] {
                let truth = rule.fold(&exact);
                for off in [-2.0, -1.0, -0.5, -1e-3, 0.0, 1e-3, 0.5, 1.0, 2.0] {
                    let q_min = truth + off * bound;
                    let check = ens.q_values_for_abort(&obs, &act, rule, q_min, &mut fast);
                    assert_eq!(
                        check.abort,
                        !rule.approves(&exact, q_min).0,
                        "{rule} at {q_min}: {check:?}"
                    );
                    assert_eq!(check.abort, !rule.approves(&fast, q_min).0);
                    if off.abs() >= 2.0 {
                        assert!(!check.recomputed, "a clear case was recomputed: {check:?}");
                    }
                }
            }
        }
        println!("scale {scale}: largest |Q_int8 - Q_f32| / margin {per_scale}");
    }
    // The margin must not be vacuous either.
    assert!(
        worst_ratio > 0.02,
        "the largest error is only {worst_ratio} of the margin"
    );
    println!("largest |Q_int8 - Q_f32| / margin: {worst_ratio}");
}

#[test]
fn an_offset_adds_to_every_value_and_the_decision_stays_the_f32_one() {
    let dims = NetDims::paper(6, 2);
    let layout = AgentLayout::new(dims, 4);
    let p = random_arena(&layout, 4.0, 7);
    let mut plain = QEnsemble::new(&layout, &p);
    let offset = ValueOffset::new(|obs: &[f32]| 10.0 * obs[0].abs());
    let mut shifted = QEnsemble::new(&layout, &p).with_offset(Some(offset.clone()));
    let mut rng = seeding::rng(4, &["test", "offset"], 0);
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for _ in 0..100 {
        let obs: Vec<f32> = (0..dims.obs).map(|_| rng.random_range(-3.0..3.0)).collect();
        let act: Vec<f32> = (0..dims.act).map(|_| rng.random_range(-1.0..1.0)).collect();
        let c = offset.at(&obs);
        plain.q_values_exact(&obs, &act, &mut a);
        shifted.q_values_exact(&obs, &act, &mut b);
        let want: Vec<f32> = a.iter().map(|q| q + c).collect();
        assert_eq!(b, want);
        assert_eq!(
            plain.q_values_fast(&obs, &act, &mut a),
            shifted.q_values_fast(&obs, &act, &mut b)
        );
        assert_eq!(b, a.iter().map(|q| q + c).collect::<Vec<_>>());
        plain.q_values_exact(&obs, &act, &mut a);
        let exact: Vec<f32> = a.iter().map(|q| q + c).collect();
        for off in [-1.0, -1e-3, 0.0, 1e-3, 1.0] {
            let q_min = AbortRule::Min.fold(&exact) + off;
            let check = shifted.q_values_for_abort(&obs, &act, AbortRule::Min, q_min, &mut b);
            assert_eq!(check.abort, !AbortRule::Min.approves(&exact, q_min).0, "{q_min}");
        }
    }
}

#[test]
fn non_finite_values_are_decided_in_f32_and_none_never_aborts() {
    let layout = AgentLayout::new(NetDims::paper(4, 2), 3);
    let p = random_arena(&layout, 1.0, 9);
    let mut ens = QEnsemble::new(&layout, &p);
    let mut out = Vec::new();
    let check = ens.q_values_for_abort(
        &[f32::NAN, 0.0, 0.0, 0.0],
        &[0.0, 0.0],
        AbortRule::Min,
        0.0,
        &mut out,
    );
    assert!(check.abort && check.recomputed);
    let check = ens.q_values_for_abort(&[0.0; 4], &[0.0, 0.0], AbortRule::None, 1e9, &mut out);
    assert!(!check.abort && !check.recomputed && out.len() == 3);
    assert_eq!(ens.len(), 3);
}
