use super::task::{TASKS, TaskConfig, make};
use crate::seeding;
use rand::Rng as _;

#[test]
fn probe() {
    for name in TASKS {
        let mut env = make(name, &TaskConfig::default()).unwrap();
        let r = env.reset(Some(1));
        println!("{name}: reset obs {:?} r_r {}", r.obs, r.reward_reset);
        let mut rng = seeding::rng(1, &["probe"], 0);
        let t = std::time::Instant::now();
        let mut rf = 0.0;
        let mut rr = 0.0;
        let mut irr = 0;
        let mut broken = 0;
        let mut maxabs = 0.0f32;
        let n = 20000;
        for i in 0..n {
            if i % env.episode_steps() == 0 {
                env.reset(None);
            }
            let a: Vec<f32> = (0..env.action_space().size())
                .map(|_| rng.random_range(-1.0..=1.0))
                .collect();
            let s = env.step(&a);
            rf += s.reward_forward;
            rr += s.reward_reset;
            if s.truth.irreversible {
                irr += 1;
            }
            if s.truth.needs_hard_reset {
                broken += 1;
                env.reset(None);
            }
            for v in &s.obs {
                maxabs = maxabs.max(v.abs());
            }
        }
        let el = t.elapsed().as_secs_f64();
        println!(
            "{name}: {:.0} steps/s mean rf {:.3} rr {:.3} irr {} broken {} maxabs {:.1} last {:?}",
            n as f64 / el,
            rf / n as f32,
            rr / n as f32,
            irr,
            broken,
            maxabs,
            env.step(&vec![0.0; env.action_space().size()]).obs
        );
    }
}
