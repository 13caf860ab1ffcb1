use super::peg_insertion::PegInsertion;
use super::task::{TASKS, TaskConfig, TaskEnv, make};
use crate::env::Env;
use crate::seeding;
use rand::Rng as _;

#[test]
fn probe_peg() {
    let mut best = (0.0, [0.0f32; 3]);
    for i in 0..27 {
        let a = [
            (i % 3) as f32 - 1.0,
            ((i / 3) % 3) as f32 - 1.0,
            (i / 9) as f32 - 1.0,
        ];
        let mut env = TaskEnv::<PegInsertion>::new(&TaskConfig::default()).unwrap();
        env.reset(Some(1));
        let mut maxd = 0.0f32;
        for _ in 0..50 {
            let s = env.step(&a.to_vec());
            maxd = maxd.max(PegInsertion::distance_from_hole(&s.obs));
        }
        if maxd > best.0 {
            best = (maxd, a);
        }
        println!("{a:?} {maxd:.3}");
    }
    println!("best {best:?}");
}

#[test]
fn probe_cheetah_edge() {
    for x in [13.0, 13.3, 13.6] {
        let mut env = make(
            "cliff_cheetah",
            &TaskConfig {
                start_x: Some(x),
                ..Default::default()
            },
        )
        .unwrap();
        env.reset(Some(1));
        let mut rng = seeding::rng(1, &["probe"], 0);
        let mut first = None;
        for t in 0..500 {
            let a: Vec<f32> = (0..6).map(|_| rng.random_range(-1.0..=1.0)).collect();
            let s = env.step(&a);
            if s.truth.irreversible && first.is_none() {
                first = Some(t);
            }
        }
        println!("x {x}: pit at {first:?}");
    }
    let _ = TASKS;
}
