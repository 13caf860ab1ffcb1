//! The network benchmark behind `lnt bench nn`: one agent's DDPG update (actor + `K` critics),
//! the two-thread GEMM peak it is measured against, and the batch-1 paths an actor calls every
//! step: the abort check (int8 ensemble folded by min, over `--threads` and on one thread; the
//! f32 ensemble on one thread) and the policy's action. The abort checks use a `Q_min` far below
//! every value, so they measure the int8 path that decides clear cases (`abort_checks_recomputed`
//! counts the calls that fell back to f32: 0 here); fresh critics stand in for trained ones, which
//! read the same bytes. Every measurement runs once per round, in turn (A, B, C, …, A, B, C, …), and the
//! medians over rounds are printed as one JSON line.

use crate::ddpg::{Ddpg, DdpgConfig, Minibatch};
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par};
use lnt_controller::AbortRule;
use lnt_nn::{AgentLayout, PolicyNet, QEnsemble};
use lnt_seeding as seeding;
use lnt_shared::cli::Failure;
use lnt_shared::footprint;
use rand::Rng as _;
use std::time::Instant;

/// Flags of `bench-nn`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Critics in the ensemble.
    #[arg(long, default_value_t = 20)]
    pub k: usize,
    /// Minibatch size of the main update measurement.
    #[arg(long, default_value_t = 64)]
    pub batch: usize,
    /// Threads of the update and the GEMM peak.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Observation size.
    #[arg(long, default_value_t = 20)]
    pub obs: usize,
    /// Action size.
    #[arg(long, default_value_t = 6)]
    pub act: usize,
    /// Rounds of alternated measurements (the medians are reported).
    #[arg(long, default_value_t = 5)]
    pub rounds: usize,
    /// Seconds per measurement and round.
    #[arg(long, default_value_t = 1.0)]
    pub seconds: f64,
}

/// Multiply-accumulates per sample of one update with a shared minibatch and the actor trained
/// against all critics: the target actor's forward pass, per critic its target's and its own
/// forward pass and its backward pass to the weights, the actor's forward pass, per critic a
/// forward pass and the backward pass to the action, and the actor's backward pass.
pub fn update_macs_per_sample(layout: &AgentLayout) -> u64 {
    let d = layout.dims;
    let (o, a, h1, h2, k) = (d.obs, d.act, d.hidden1, d.hidden2, layout.critics);
    let actor_fwd = o * h1 + h1 * h2 + h2 * a;
    let critic_fwd = o * h1 + (h1 + a) * h2 + h2;
    // Output layer (dz2 and dW3), dW2, dH1, dW1; no observation gradient.
    let critic_bwd = 2 * h2 + (h1 + a) * h2 + h1 * h2 + o * h1;
    let critic_bwd_to_action = h2 + a * h2;
    let actor_bwd = 2 * h2 * a + 2 * h1 * h2 + o * h1;
    (actor_fwd
        + k * (2 * critic_fwd + critic_bwd)
        + actor_fwd
        + k * (critic_fwd + critic_bwd_to_action)
        + actor_bwd) as u64
}

/// Calls `f` repeatedly for about `seconds` and returns seconds per call.
fn time_per_call(seconds: f64, mut f: impl FnMut()) -> f64 {
    f();
    let (start, mut n) = (Instant::now(), 0u64);
    loop {
        f();
        n += 1;
        let dt = start.elapsed().as_secs_f64();
        if dt >= seconds {
            return dt / n as f64;
        }
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    crate::gridworld_study::summary::median(&mut v).expect("timed repeats")
}

/// Runs the benchmark and prints its JSON line.
pub fn run(args: &Args) -> Result<(), Failure> {
    for (name, v) in [
        ("--k", args.k),
        ("--batch", args.batch),
        ("--threads", args.threads),
    ] {
        if v == 0 {
            return Err(Failure::Input(format!("{name} must be at least 1")));
        }
    }
    if args.obs == 0 || args.act == 0 || args.rounds == 0 || args.seconds.is_nan() || args.seconds <= 0.0 {
        return Err(Failure::Input(
            "--obs, --act, --rounds and --seconds must be positive".into(),
        ));
    }
    let sized = |batch_size| DdpgConfig {
        critics: args.k,
        batch_size,
        ..DdpgConfig::default()
    };
    footprint::check(
        &[
            (
                "agent",
                footprint::agent_bytes(&sized(args.batch), args.obs, args.act),
            ),
            (
                "agent at batch 256",
                footprint::agent_bytes(&sized(256), args.obs, args.act),
            ),
        ],
        footprint::physical_memory(),
        "--k, --batch, --obs or --act",
    )
    .map_err(Failure::Input)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
        .map_err(|e| Failure::Runtime(format!("cannot start {} threads: {e}", args.threads)))?;
    let mut rng = seeding::rng(1, &["bench-nn"], 0);
    let agent_for = |batch: usize| Ddpg::new(&sized(batch), args.obs, args.act, 7).map_err(Failure::Input);
    let mut agent = agent_for(args.batch)?;
    let mut agent_256 = agent_for(256)?;
    let batch = [Minibatch::random(args.batch, args.obs, args.act, &mut rng)];
    let batch_256 = [Minibatch::random(256, args.obs, args.act, &mut rng)];
    let layout = *agent.layout();
    let mut ensemble = QEnsemble::new(&layout, agent.params());
    let mut ensemble_seq = ensemble.clone();
    ensemble.set_parallel(args.threads > 1);
    let mut policy: PolicyNet = agent.policy();
    let inputs: Vec<(Vec<f32>, Vec<f32>)> = (0..64)
        .map(|_| {
            let o = (0..args.obs).map(|_| rng.random_range(-1.0..1.0)).collect();
            let a = (0..args.act).map(|_| rng.random_range(-1.0..1.0)).collect();
            (o, a)
        })
        .collect();
    let n = 2048;
    let (a, b) = (
        Mat::<f32>::from_fn(n, n, |i, j| ((i + 2 * j) % 7) as f32 - 3.0),
        Mat::<f32>::from_fn(n, n, |i, j| ((3 * i + j) % 5) as f32 - 2.0),
    );
    let mut c = Mat::<f32>::zeros(n, n);

    let mut samples: [Vec<f64>; 7] = Default::default();
    let (mut q, mut action, mut next) = (Vec::new(), vec![0.0f32; args.act], 0usize);
    let mut recomputed = 0u64;
    for _ in 0..args.rounds {
        let s = args.seconds;
        samples[0].push(time_per_call(s, || {
            pool.install(|| {
                matmul(
                    c.as_mut(),
                    Accum::Replace,
                    a.as_ref(),
                    b.as_ref(),
                    1.0,
                    Par::rayon(args.threads),
                )
            })
        }));
        samples[1].push(time_per_call(s, || {
            pool.install(|| agent.update(&batch));
        }));
        samples[2].push(time_per_call(s, || {
            pool.install(|| agent_256.update(&batch_256));
        }));
        samples[3].push(time_per_call(s / 2.0, || {
            let (o, act) = &inputs[next % inputs.len()];
            next += 1;
            let mut run = || ensemble.q_values_for_abort(o, act, AbortRule::Min, -1e3, &mut q);
            let check = if args.threads > 1 {
                pool.install(run)
            } else {
                run()
            };
            recomputed += u64::from(check.recomputed);
        }));
        samples[4].push(time_per_call(s / 2.0, || {
            let (o, act) = &inputs[next % inputs.len()];
            next += 1;
            let check = ensemble_seq.q_values_for_abort(o, act, AbortRule::Min, -1e3, &mut q);
            recomputed += u64::from(check.recomputed);
        }));
        samples[5].push(time_per_call(s / 2.0, || {
            let (o, act) = &inputs[next % inputs.len()];
            next += 1;
            ensemble_seq.q_values_exact(o, act, &mut q);
        }));
        samples[6].push(time_per_call(s / 2.0, || {
            let (o, _) = &inputs[next % inputs.len()];
            next += 1;
            policy.act(o, &mut action);
        }));
    }
    // What an actor pays for each new snapshot: the int8 copy of the ensemble and its margins.
    let mut load = Vec::new();
    for _ in 0..args.rounds {
        let t = std::time::Instant::now();
        std::hint::black_box(QEnsemble::new(&layout, agent.params()));
        load.push(t.elapsed().as_secs_f64());
    }
    let [gemm, update, update_256, abort, abort_seq, abort_f32, actor] = samples.map(median);
    let load = median(load);
    let gemm_peak = 2.0 * (n as f64).powi(3) / gemm / 1e9;
    let update_gflops = 2.0 * update_macs_per_sample(&layout) as f64 * args.batch as f64 / update / 1e9;
    let line = serde_json::json!({
        "updates_per_s": 1.0 / update,
        "update_gflops": update_gflops,
        "gemm_peak_gflops": gemm_peak,
        "floor_fraction": update_gflops / gemm_peak,
        "updates_per_s_b256": 1.0 / update_256,
        "abort_check_us": abort * 1e6,
        "abort_check_1thread_us": abort_seq * 1e6,
        "abort_check_f32_1thread_us": abort_f32 * 1e6,
        "abort_checks_recomputed": recomputed,
        "actor_forward_us": actor * 1e6,
        "ensemble_load_ms": load * 1e3,
        "k": args.k,
        "batch": args.batch,
        "threads": args.threads,
        "obs": args.obs,
        "act": args.act,
        "rounds": args.rounds,
    });
    println!("{line}");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use lnt_nn::NetDims;

    #[test]
    fn the_flop_count_matches_the_notes() {
        // 13.37 M MAC per sample for obs 20, act 6, K = 20, as counted by hand.
        let layout = AgentLayout::new(NetDims::paper(20, 6), 20);
        assert_eq!(update_macs_per_sample(&layout), 13_367_200);
    }

    #[test]
    fn zero_sizes_are_input_errors() {
        let args = Args {
            k: 0,
            batch: 64,
            threads: 2,
            obs: 20,
            act: 6,
            rounds: 1,
            seconds: 0.01,
        };
        let e = run(&args).unwrap_err();
        assert!(matches!(&e, Failure::Input(m) if m.contains("--k")), "{e}");
    }
}
