//! How often exploration noise alone puts the ball in the cup: `cargo run --release -p lnt-nn
//! --example cup_exploration -- [SIGMA] [THETA] [STEPS]` runs ball in cup under a still policy
//! (action 0) perturbed by Ornstein–Uhlenbeck noise (dt 1, reset every episode, as the actors'
//! forward noise), 1000-step episodes from hard resets, and prints the steps with the ball in the
//! cup and the episodes with at least one. A status-quo learner never sees a catch that this
//! never makes (`docs/results.md`, "Ball in cup").

use lnt_envs::ball_in_cup::BallInCup;
use lnt_envs::env::Env;
use lnt_envs::task::{TaskConfig, TaskEnv};
use lnt_nn::noise::{ExplorationNoise, NoiseKind};

fn main() {
    let arg = |i: usize, default: f64| {
        std::env::args()
            .nth(i)
            .map_or(default, |s| s.parse().expect("a number"))
    };
    let (sigma, theta, steps) = (
        arg(1, 0.2) as f32,
        arg(2, 0.15) as f32,
        arg(3, 100_000.0) as usize,
    );
    let mut env = TaskEnv::<BallInCup>::new(&TaskConfig::default()).expect("ball in cup");
    let kind = NoiseKind::OrnsteinUhlenbeck {
        theta,
        sigma,
        dt: 1.0,
    };
    let mut noise = ExplorationNoise::new(kind, 2, lnt_seeding::rng(1, &["cup-exploration"], 0));
    let (mut inside, mut episodes_with_catch, mut caught) = (0usize, 0usize, false);
    for t in 0..steps {
        if t % 1000 == 0 {
            episodes_with_catch += usize::from(caught);
            caught = false;
            env.reset(Some(t as u64));
            noise.reset();
        }
        let mut action = vec![0.0f32; 2];
        noise.perturb(&mut action);
        let step = env.step(&action);
        if BallInCup::in_cup(&step.obs) {
            inside += 1;
            caught = true;
        }
    }
    episodes_with_catch += usize::from(caught);
    println!(
        "{{\"sigma\":{sigma},\"theta\":{theta},\"steps\":{steps},\"in_cup_steps\":{inside},\"episodes\":{},\"episodes_with_a_catch\":{episodes_with_catch}}}",
        steps.div_ceil(1000)
    );
}
