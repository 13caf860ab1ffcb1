//! A goal-conditioned agent's extra inputs: the networks read `[obs; goal]` (and a critic's
//! action after it), the learner feeding each sample its own goal, everything outside the
//! learner one fixed goal folded into the first layers.
//!
//! The reset agent with `reset.goal_relabel` learns toward targets relabeled from its replay and
//! acts toward the start. The actors, the int8 abort check, the evaluator and the checkpoints'
//! snapshots take networks on the task's observation alone, in the snapshot's layout: for the
//! start goal `g`, `W·[s; g] + b = W_s·s + (b + W_g·g)`, exact up to rounding, and the goal's
//! columns dropped.

use super::batch::Minibatch;
use lnt_nn::layout::{AgentLayout, MemberLayout};

/// Copies member `src` (inputs `[obs; goal; rest]` in its first layer) into `dst` (inputs
/// `[obs; rest]`) with `goal` folded into the first layer's bias.
fn fold_member(
    src_layout: &MemberLayout,
    src: &[f32],
    dst_layout: &MemberLayout,
    dst: &mut [f32],
    obs_dim: usize,
    goal: &[f32],
) {
    let (s1, d1) = (&src_layout.layers[0], &dst_layout.layers[0]);
    let rows = s1.outputs;
    assert_eq!(d1.outputs, rows);
    assert_eq!(
        s1.inputs,
        d1.inputs + goal.len(),
        "the goal's columns are the difference"
    );
    let col = |l: &lnt_nn::layout::Dense, j: usize| l.weight + j * rows..l.weight + (j + 1) * rows;
    let mut bias: Vec<f64> = src[s1.bias_range()].iter().map(|&b| f64::from(b)).collect();
    for (j, &g) in goal.iter().enumerate() {
        for (b, &w) in bias.iter_mut().zip(&src[col(s1, obs_dim + j)]) {
            *b += f64::from(w) * f64::from(g);
        }
    }
    for j in 0..d1.inputs {
        let from = if j < obs_dim { j } else { j + goal.len() };
        dst[col(d1, j)].copy_from_slice(&src[col(s1, from)]);
    }
    for (d, b) in dst[d1.bias_range()].iter_mut().zip(bias) {
        *d = b as f32;
    }
    for (s, d) in src_layout.layers[1..].iter().zip(&dst_layout.layers[1..]) {
        dst[d.weight_range()].copy_from_slice(&src[s.weight_range()]);
        dst[d.bias_range()].copy_from_slice(&src[s.bias_range()]);
    }
}

/// The arena `params` of the goal-conditioned `trained` layout as an arena of `acting` (the
/// same networks on observations of `acting.dims.obs`), with `goal` folded in.
pub fn fold(trained: &AgentLayout, acting: &AgentLayout, params: &[f32], goal: &[f32]) -> Vec<f32> {
    let obs_dim = acting.dims.obs;
    assert_eq!(trained.dims.obs, obs_dim + goal.len());
    assert_eq!(trained.critics, acting.critics);
    let mut out = vec![0.0f32; acting.len()];
    let (actor_out, critics_out) = out.split_at_mut(acting.actor.len);
    fold_member(
        &trained.actor,
        trained.actor_params(params),
        &acting.actor,
        actor_out,
        obs_dim,
        goal,
    );
    for (k, c) in critics_out.chunks_exact_mut(acting.critic.len).enumerate() {
        let src = trained.critic_params(params, k);
        fold_member(&trained.critic, src, &acting.critic, c, obs_dim, goal);
    }
    out
}

/// `src` (observations of `obs_dim`) into `dst` (of `obs_dim + goal_dim`), sample `i` with the
/// goal `goals[i]` (`goal_dim × size`, feature-major) after its state and its next state. The
/// rewards are `src`'s; the caller writes the relabeled ones.
pub fn with_goals(src: &Minibatch, goals: &[f32], dst: &mut Minibatch) {
    let (o, n) = (src.obs_dim, dst.obs_dim);
    let g = n - o;
    assert_eq!((src.size, src.act_dim), (dst.size, dst.act_dim));
    assert_eq!(goals.len(), g * src.size);
    for i in 0..src.size {
        let goal = &goals[i * g..(i + 1) * g];
        for (to, from) in [(&mut dst.obs, &src.obs), (&mut dst.next_obs, &src.next_obs)] {
            to[i * n..i * n + o].copy_from_slice(&from[i * o..(i + 1) * o]);
            to[i * n + o..(i + 1) * n].copy_from_slice(goal);
        }
    }
    dst.action.copy_from_slice(&src.action);
    dst.reward.copy_from_slice(&src.reward);
    dst.bootstrap.copy_from_slice(&src.bootstrap);
}

#[cfg(test)]
mod tests {
    use super::*;
    use lnt_nn::infer::{Scratch, actor_action, critic_value};
    use lnt_nn::layout::{ActionAt, Activation, NetDims};
    use rand::Rng as _;

    #[test]
    fn folded_networks_on_the_observation_equal_the_trained_ones_given_the_goal() {
        let (obs, goal) = (5, vec![0.45, -0.3]);
        let dims = |obs| NetDims {
            obs,
            act: 2,
            hidden1: 16,
            hidden2: 8,
        };
        for action_at in [ActionAt::Layer2, ActionAt::Layer1] {
            let trained = AgentLayout::with_networks(dims(obs + 2), 3, Activation::Tanh, action_at);
            let acting = AgentLayout::with_networks(dims(obs), 3, Activation::Tanh, action_at);
            let mut rng = lnt_seeding::rng(9, &["test"], 0);
            let params: Vec<f32> = (0..trained.len()).map(|_| rng.random_range(-0.5..0.5)).collect();
            let folded = fold(&trained, &acting, &params, &goal);
            assert_eq!(folded.len(), acting.len());
            let (mut s_in, mut s_out) = (Scratch::new(trained.dims), Scratch::new(acting.dims));
            for _ in 0..20 {
                let s: Vec<f32> = (0..obs).map(|_| rng.random_range(-2.0..2.0)).collect();
                let sg: Vec<f32> = s.iter().chain(&goal).copied().collect();
                let action = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
                let (mut a_goal, mut a_fold) = ([0.0; 2], [0.0; 2]);
                actor_action(
                    &trained.actor,
                    trained.actor_params(&params),
                    &sg,
                    &mut a_goal,
                    &mut s_in,
                );
                actor_action(
                    &acting.actor,
                    acting.actor_params(&folded),
                    &s,
                    &mut a_fold,
                    &mut s_out,
                );
                for (x, y) in a_goal.iter().zip(&a_fold) {
                    assert!((x - y).abs() < 1e-5, "{action_at:?}: actor {x} vs {y}");
                }
                for k in 0..3 {
                    let q_goal = critic_value(
                        &trained.critic,
                        trained.critic_params(&params, k),
                        &sg,
                        &action,
                        &mut s_in,
                    );
                    let q_fold = critic_value(
                        &acting.critic,
                        acting.critic_params(&folded, k),
                        &s,
                        &action,
                        &mut s_out,
                    );
                    assert!(
                        (q_goal - q_fold).abs() < 1e-5,
                        "{action_at:?}: critic {k}: {q_goal} vs {q_fold}"
                    );
                }
            }
        }
    }

    #[test]
    fn each_sample_gets_its_goal_after_its_states() {
        let mut rng = lnt_seeding::rng(2, &["test"], 0);
        let src = Minibatch::random(3, 2, 1, &mut rng);
        let mut dst = Minibatch::new(3, 4, 1);
        let goals = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        with_goals(&src, &goals, &mut dst);
        for i in 0..3 {
            assert_eq!(dst.obs[i * 4..i * 4 + 2], src.obs[i * 2..i * 2 + 2]);
            assert_eq!(dst.next_obs[i * 4..i * 4 + 2], src.next_obs[i * 2..i * 2 + 2]);
            assert_eq!(dst.obs[i * 4 + 2..i * 4 + 4], goals[i * 2..i * 2 + 2]);
            assert_eq!(dst.next_obs[i * 4 + 2..i * 4 + 4], goals[i * 2..i * 2 + 2]);
        }
        assert_eq!(
            (&dst.action, &dst.reward, &dst.bootstrap),
            (&src.action, &src.reward, &src.bootstrap)
        );
    }
}
