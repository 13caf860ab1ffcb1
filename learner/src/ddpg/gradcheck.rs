//! Finite-difference gradient checks against an f64 reference with the exact tanh (or ReLU): one
//! layer on its own, then the whole critic loss and the whole actor objective as the update
//! computes them (for every actor objective, shared and per-critic minibatches, both hidden
//! activations, small and paper sizes).
//! The f32 gradients must agree to a relative error below 1e-3 per tensor.

use super::dense::{activation_backward, bias_activate, gemm, view, view_mut, weight_grads};
use super::smoothing::{smoothing_noise, smoothing_stream};
use super::{ActorObjective, Ddpg, DdpgConfig, Minibatch};
use lnt_nn::layout::{ActionAt, Activation, Dense, MemberLayout};
use lnt_seeding as seeding;
use lnt_shared::ddpg_config::TdTarget;
use rand::Rng as _;

fn layer(l: &Dense, p: &[f64], x: &[f64], f: Option<Activation>) -> Vec<f64> {
    (0..l.outputs)
        .map(|i| {
            let z = p[l.bias + i]
                + (0..l.inputs)
                    .map(|j| p[l.weight + i + j * l.outputs] * x[j])
                    .sum::<f64>();
            match f {
                Some(Activation::Tanh) => z.tanh(),
                Some(Activation::Relu) => z.max(0.0),
                None => z,
            }
        })
        .collect()
}

fn actor_ref(m: &MemberLayout, p: &[f64], obs: &[f64]) -> Vec<f64> {
    let h = Some(m.hidden);
    let h1 = layer(&m.layers[0], p, obs, h);
    layer(
        &m.layers[2],
        p,
        &layer(&m.layers[1], p, &h1, h),
        Some(Activation::Tanh),
    )
}

fn critic_ref(m: &MemberLayout, p: &[f64], obs: &[f64], act: &[f64]) -> f64 {
    let h = Some(m.hidden);
    let h2 = match m.action_at {
        ActionAt::Layer2 => {
            let mut x2 = layer(&m.layers[0], p, obs, h);
            x2.extend_from_slice(act);
            layer(&m.layers[1], p, &x2, h)
        }
        ActionAt::Layer1 => {
            let x1: Vec<f64> = obs.iter().chain(act).copied().collect();
            layer(&m.layers[1], p, &layer(&m.layers[0], p, &x1, h), h)
        }
    };
    layer(&m.layers[2], p, &h2, None)[0]
}

fn to64(x: &[f32]) -> Vec<f64> {
    x.iter().map(|v| f64::from(*v)).collect()
}

fn col(x: &[f32], i: usize, n: usize) -> Vec<f64> {
    to64(&x[i * n..(i + 1) * n])
}

/// Central differences of `f` at `p` for `coords`, with steps `step·(1 + |p_i|)`.
fn fd(f: &dyn Fn(&[f64]) -> f64, p: &[f64], coords: &[usize], step: f64) -> Vec<f64> {
    let mut q = p.to_vec();
    coords
        .iter()
        .map(|&i| {
            let h = step * (1.0 + p[i].abs());
            q[i] = p[i] + h;
            let up = f(&q);
            q[i] = p[i] - h;
            let down = f(&q);
            q[i] = p[i];
            (up - down) / (2.0 * h)
        })
        .collect()
}

/// Checks `analytic` (f32) against `reference` at `coords`: relative error below 1e-3 in norm,
/// and elementwise against the tensor's scale.
fn agree(name: &str, analytic: &[f32], coords: &[usize], reference: &[f64]) {
    let (mut diff, mut norm, mut max) = (0.0f64, 0.0f64, 0.0f64);
    for (&i, r) in coords.iter().zip(reference) {
        diff += (f64::from(analytic[i]) - r).powi(2);
        norm += r * r;
        max = max.max(r.abs());
    }
    let rel = (diff / norm).sqrt();
    assert!(norm > 0.0, "{name}: the reference gradient is zero");
    assert!(rel < 1e-3, "{name}: relative error {rel}");
    for (&i, r) in coords.iter().zip(reference) {
        let e = (f64::from(analytic[i]) - r).abs() / (r.abs() + 0.01 * max);
        assert!(e < 1e-3, "{name}[{i}]: {} vs {r}", analytic[i]);
    }
}

/// Every coordinate of each tensor of `m` (offset by `at`), or `per_tensor` sampled ones.
fn tensors(
    m: &MemberLayout,
    at: usize,
    per_tensor: Option<usize>,
    rng: &mut seeding::Rng,
) -> Vec<(String, Vec<usize>)> {
    let mut out = Vec::new();
    for (li, l) in m.layers.iter().enumerate() {
        for (what, r) in [("W", l.weight_range()), ("b", l.bias_range())] {
            let coords: Vec<usize> = match per_tensor {
                Some(n) if r.len() > n => (0..n).map(|_| at + rng.random_range(r.clone())).collect(),
                _ => r.map(|i| at + i).collect(),
            };
            out.push((format!("{what}{}", li + 1), coords));
        }
    }
    out
}

#[test]
fn one_tanh_layer_gives_its_weight_bias_and_input_gradients() {
    let (inputs, outputs, b) = (7, 5, 4);
    let l = Dense {
        inputs,
        outputs,
        weight: 0,
        bias: 48,
    };
    let mut rng = seeding::rng(1, &["gradcheck", "layer"], 0);
    let mut p = vec![0.0f32; 64];
    for i in (0..35).chain(48..53) {
        p[i] = rng.random_range(-0.8..0.8);
    }
    let x: Vec<f32> = (0..inputs * b).map(|_| rng.random_range(-1.5..1.5)).collect();
    let c: Vec<f32> = (0..outputs * b).map(|_| rng.random_range(-1.0..1.0)).collect();
    // L = Σ c ⊙ tanh(W·x + b).
    let mut y = vec![0.0f32; outputs * b];
    gemm(
        view_mut(&mut y, outputs, b, outputs),
        view(&p, outputs, inputs, outputs),
        view(&x, inputs, b, inputs),
        false,
    );
    bias_activate(&mut y, outputs, b, &p[48..53], Activation::Tanh);
    let mut dz = c.clone();
    activation_backward(&mut dz, outputs, &y, outputs, outputs, b, Activation::Tanh);
    let mut g = vec![0.0f32; 64];
    let (gw, gb) = g.split_at_mut(48);
    weight_grads(&mut gw[..35], &mut gb[..5], &dz, view(&x, inputs, b, inputs));
    let mut dx = vec![0.0f32; inputs * b];
    gemm(
        view_mut(&mut dx, inputs, b, inputs),
        view(&p, outputs, inputs, outputs).transpose(),
        view(&dz, outputs, b, outputs),
        false,
    );

    let loss = |p: &[f64], x: &[f64]| -> f64 {
        (0..b)
            .map(|s| {
                let ys = layer(&l, p, &x[s * inputs..(s + 1) * inputs], Some(Activation::Tanh));
                ys.iter()
                    .zip(&c[s * outputs..])
                    .map(|(y, c)| y * f64::from(*c))
                    .sum::<f64>()
            })
            .sum()
    };
    let (p64, x64) = (to64(&p), to64(&x));
    let coords: Vec<usize> = (0..35).collect();
    agree("W", &g, &coords, &fd(&|q| loss(q, &x64), &p64, &coords, 1e-5));
    let coords: Vec<usize> = (48..53).collect();
    agree("b", &g, &coords, &fd(&|q| loss(q, &x64), &p64, &coords, 1e-5));
    let coords: Vec<usize> = (0..inputs * b).collect();
    agree("x", &dx, &coords, &fd(&|q| loss(&p64, q), &x64, &coords, 1e-5));
}

/// Runs a few updates, then one more, and checks its gradients: each critic's TD loss (targets
/// from the target networks, held fixed) at the critics before the update, and the actor's
/// objective at the actor before the update against the critics after it.
fn check_update(cfg: &DdpgConfig, obs: usize, act: usize, per_tensor: Option<usize>) {
    let mut rng = seeding::rng(7, &["gradcheck", "update"], 0);
    let mut agent = Ddpg::new(cfg, obs, act, 11).unwrap();
    agent.keep_critic_grads();
    let n = cfg.minibatches();
    let mut batches: Vec<Minibatch> = (0..n)
        .map(|_| Minibatch::random(cfg.batch_size, obs, act, &mut rng))
        .collect();
    for _ in 0..3 {
        agent.update(&batches);
    }
    // A fresh minibatch for the checked update.
    batches = (0..n)
        .map(|_| Minibatch::random(cfg.batch_size, obs, act, &mut rng))
        .collect();
    let before = agent.clone();
    agent.update(&batches);
    let layout = *agent.layout();
    assert_eq!(
        layout,
        cfg.layout(obs, act),
        "the agent has the networks its configuration names"
    );
    // A ReLU unit near its kink would flip inside a step of 1e-5; smooth tanh networks keep
    // the larger step, which rounds less.
    let step = match cfg.activation {
        Activation::Relu => 1e-7,
        Activation::Tanh => 1e-5,
    };
    let (m_a, m_c) = (layout.actor, layout.critic);
    let (p0, t0, p1) = (
        to64(before.params()),
        to64(before.target_params()),
        to64(agent.params()),
    );
    let g = agent.grads();
    let b = cfg.batch_size;
    let (lo, hi) = cfg.td_range();

    // The target actions, with the update's smoothing noise drawn as the agent draws it.
    let t = before.updates() + 1;
    let next_actions = |k: usize| -> Vec<Vec<f64>> {
        let mb = &batches[k.min(n - 1)];
        let critic = cfg.per_critic_batches.then_some(k);
        let mut noise = smoothing_noise(
            cfg.target_noise,
            cfg.target_noise_clip,
            smoothing_stream(11, t, critic),
        );
        (0..b)
            .map(|i| {
                let a2 = actor_ref(&m_a, &t0[..m_a.len], &col(&mb.next_obs, i, obs));
                if cfg.target_noise > 0.0 {
                    a2.iter()
                        .map(|a| (a + f64::from(noise())).clamp(-1.0, 1.0))
                        .collect()
                } else {
                    a2
                }
            })
            .collect()
    };
    let target_q = |k: usize, j: usize, i: usize, a2: &[f64]| {
        let at = layout.critic_offset(j);
        let s2 = col(&batches[k.min(n - 1)].next_obs, i, obs);
        critic_ref(&m_c, &t0[at..at + m_c.len], &s2, a2)
    };
    for k in 0..cfg.critics {
        let mb = &batches[k.min(n - 1)];
        let at = layout.critic_offset(k);
        let a2 = next_actions(k);
        let y: Vec<f64> = (0..b)
            .map(|i| {
                let q2 = match cfg.td_target {
                    TdTarget::Own => target_q(k, k, i, &a2[i]),
                    TdTarget::Min => (0..cfg.critics)
                        .map(|j| target_q(k, j, i, &a2[i]))
                        .fold(f64::INFINITY, f64::min),
                };
                ((f64::from(mb.reward[i]) - f64::from(cfg.reward_shift)) * f64::from(cfg.reward_scale)
                    + f64::from(cfg.gamma) * f64::from(mb.bootstrap[i]) * q2)
                    .clamp(f64::from(lo), f64::from(hi))
            })
            .collect();
        let loss = |q: &[f64]| {
            (0..b)
                .map(|i| {
                    (critic_ref(
                        &m_c,
                        &q[at..at + m_c.len],
                        &col(&mb.obs, i, obs),
                        &col(&mb.action, i, act),
                    ) - y[i])
                        .powi(2)
                })
                .sum::<f64>()
                / b as f64
        };
        for (name, coords) in tensors(&m_c, at, per_tensor, &mut rng) {
            agree(
                &format!("critic {k} {name}"),
                g,
                &coords,
                &fd(&loss, &p0, &coords, step),
            );
        }
    }

    let mb = &batches[0];
    let objective = |q: &[f64]| {
        let mut total = 0.0;
        for i in 0..b {
            let s = col(&mb.obs, i, obs);
            let a = actor_ref(&m_a, &q[..m_a.len], &s);
            let values: Vec<f64> = (0..cfg.critics)
                .map(|k| {
                    let at = layout.critic_offset(k);
                    critic_ref(&m_c, &p1[at..at + m_c.len], &s, &a)
                })
                .collect();
            total += match cfg.actor_objective {
                ActorObjective::Mean => values.iter().sum::<f64>() / values.len() as f64,
                ActorObjective::Min => values.iter().copied().fold(f64::INFINITY, f64::min),
                ActorObjective::Single(j) => values[j],
            };
        }
        -total / b as f64
    };
    for (name, coords) in tensors(&m_a, 0, per_tensor, &mut rng) {
        agree(
            &format!("actor {name}"),
            g,
            &coords,
            &fd(&objective, &p0, &coords, step),
        );
    }
}

fn small(objective: ActorObjective, per_critic_batches: bool) -> DdpgConfig {
    DdpgConfig {
        critics: 3,
        hidden1: 24,
        hidden2: 16,
        batch_size: 8,
        actor_lr: 1e-2,
        critic_lr: 1e-2,
        tau: 0.3,
        actor_objective: objective,
        per_critic_batches,
        ..DdpgConfig::default()
    }
}

#[test]
fn critic_and_actor_gradients_with_the_mean_objective() {
    check_update(&small(ActorObjective::Mean, false), 5, 3, None);
}

#[test]
fn critic_and_actor_gradients_with_the_min_and_single_objectives() {
    check_update(&small(ActorObjective::Min, false), 4, 2, None);
    check_update(&small(ActorObjective::Single(1), false), 4, 2, None);
}

#[test]
fn critic_and_actor_gradients_with_per_critic_minibatches() {
    check_update(&small(ActorObjective::Mean, true), 5, 3, None);
}

#[test]
fn critic_gradients_with_td3_targets() {
    let min_target = DdpgConfig {
        td_target: TdTarget::Min,
        ..small(ActorObjective::Mean, false)
    };
    check_update(&min_target, 5, 3, None);
    let smoothed = DdpgConfig {
        target_noise: 0.2,
        target_noise_clip: 0.3,
        ..min_target
    };
    check_update(&smoothed, 5, 3, None);
    let per_critic = DdpgConfig {
        target_noise: 0.2,
        ..small(ActorObjective::Mean, true)
    };
    check_update(&per_critic, 4, 2, None);
}

#[test]
fn critic_and_actor_gradients_with_relu_hidden_layers() {
    let relu = DdpgConfig {
        activation: Activation::Relu,
        ..small(ActorObjective::Mean, false)
    };
    check_update(&relu, 5, 3, None);
    let td3 = DdpgConfig {
        td_target: TdTarget::Min,
        target_noise: 0.2,
        policy_delay: 2,
        ..relu
    };
    check_update(&td3, 4, 2, None);
}

#[test]
fn critic_and_actor_gradients_with_the_action_at_the_critics_first_layer() {
    for activation in [Activation::Tanh, Activation::Relu] {
        let first = DdpgConfig {
            activation,
            critic_action_at: ActionAt::Layer1,
            td_target: TdTarget::Min,
            target_noise: 0.2,
            ..small(ActorObjective::Mean, false)
        };
        check_update(&first, 5, 3, None);
    }
    let per_critic = DdpgConfig {
        critic_action_at: ActionAt::Layer1,
        reward_shift: 0.25,
        reward_scale: 20.0,
        ..small(ActorObjective::Min, true)
    };
    check_update(&per_critic, 4, 2, None);
}

#[test]
fn paper_size_gradients_on_sampled_coordinates() {
    let cfg = DdpgConfig {
        critics: 2,
        batch_size: 16,
        ..DdpgConfig::default()
    };
    check_update(&cfg, 20, 6, Some(12));
}

#[test]
fn the_min_value_gradient_is_the_lowest_critics_action_gradient() {
    // Critics trained a little, so that they differ and a different one is the lowest at
    // different samples; `da` starts nonzero, to check that the gradient is added to it.
    let (obs, act, w) = (5, 3, 2.5);
    let cfg = small(ActorObjective::Mean, false);
    let mut rng = seeding::rng(7, &["gradcheck", "min-value"], 0);
    let mut agent = Ddpg::new(&cfg, obs, act, 13).unwrap();
    for _ in 0..5 {
        agent.update(&[Minibatch::random(cfg.batch_size, obs, act, &mut rng)]);
    }
    let b = cfg.batch_size;
    let mb = Minibatch::random(b, obs, act, &mut rng);
    let start: Vec<f32> = (0..act * b).map(|i| (i % 7) as f32 * 0.1).collect();
    let mut da = start.clone();
    agent.add_min_value_gradient(&mb.obs, &mb.action, b, w, f32::INFINITY, &mut da);
    let added: Vec<f32> = da.iter().zip(&start).map(|(x, s)| x - s).collect();
    let layout = *agent.layout();
    let p = to64(agent.params());
    let critic = |k: usize| &p[layout.actor.len + k * layout.critic.len..][..layout.critic.len];
    // Each critic's value at sample `i` of the actions `a`, and their minimum.
    let values_at = |a: &[f64], i: usize| -> Vec<f64> {
        (0..cfg.critics)
            .map(|k| {
                critic_ref(
                    &layout.critic,
                    critic(k),
                    &col(&mb.obs, i, obs),
                    &a[i * act..(i + 1) * act],
                )
            })
            .collect()
    };
    let folded = |a: &[f64], i: usize| values_at(a, i).into_iter().fold(f64::INFINITY, f64::min);
    let objective = |a: &[f64]| -f64::from(w) / b as f64 * (0..b).map(|i| folded(a, i)).sum::<f64>();
    let actions = to64(&mb.action);
    let lowest: std::collections::BTreeSet<usize> = (0..b)
        .map(|i| {
            let v = values_at(&actions, i);
            (0..v.len()).fold(0, |best, k| if v[k] < v[best] { k } else { best })
        })
        .collect();
    assert!(
        lowest.len() > 1,
        "more than one critic is the lowest somewhere: {lowest:?}"
    );
    let coords: Vec<usize> = (0..act * b).collect();
    let reference = fd(&objective, &actions, &coords, 1e-4);
    agree("min value action gradient", &added, &coords, &reference);
    // As a penalty below a threshold between the samples' values: the samples above it add
    // nothing.
    let mut values: Vec<f64> = (0..b).map(|i| folded(&actions, i)).collect();
    values.sort_by(f64::total_cmp);
    let below = 0.5 * (values[b / 2 - 1] + values[b / 2]);
    let penalty =
        |a: &[f64]| f64::from(w) / b as f64 * (0..b).map(|i| (below - folded(a, i)).max(0.0)).sum::<f64>();
    let mut hinged = vec![0.0; act * b];
    agent.add_min_value_gradient(&mb.obs, &mb.action, b, w, below as f32, &mut hinged);
    let reference = fd(&penalty, &actions, &coords, 1e-4);
    agree("hinged min value action gradient", &hinged, &coords, &reference);
    let zero = (0..b)
        .filter(|&i| hinged[i * act..(i + 1) * act].iter().all(|g| *g == 0.0))
        .count();
    assert_eq!(zero, b / 2, "the samples above the threshold");
}
