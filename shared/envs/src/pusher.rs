//! Pusher: a planar 3-link arm seen from above (no gravity) pushes a puck across a table to a
//! goal. A puck pushed past the table's edge falls off for good: it is frozen where it left and
//! no longer touches anything, until a hard reset. Rewards and start distribution:
//! [`super::spec`].

use super::articulation::{self, ArmLink, Articulation, Hinge};
use super::physics::{self, OBJECT, ROBOT, Settings, Sim, Snapshot};
use super::rewards::{self, ResetGoal, ResetPotential};
use super::scene::{Role, Scene};
use super::task::{Model, Options};
use lnt_seeding::Rng;
use rand::Rng as _;
use rapier2d::prelude::*;

/// The registry name.
pub const NAME: &str = "pusher";
/// Where the puck starts (m; the arm's base is the origin).
pub const PUCK_START: [f32; 2] = [0.45, -0.3];
/// Where the forward task wants the puck.
pub const GOAL: [f32; 2] = [0.45, 0.3];
/// The table: the puck's centre must stay within these x and y bounds (m).
pub const TABLE_X: [f32; 2] = [-0.3, 0.75];
/// The table's y bounds (m).
pub const TABLE_Y: [f32; 2] = [-0.6, 0.6];
/// The puck's radius (m).
pub const PUCK_RADIUS: f32 = 0.05;
/// Torque per unit of action (N·m).
pub const GEAR: f32 = 2.0;

/// 5 × 0.01 s rapier steps per env step, one solver iteration (`docs/design/rapier.md`).
pub const SETTINGS: Settings = Settings {
    dt: 0.01,
    substeps: 5,
    solver_iterations: 1,
    static_contact_hz: 480.0,
    gravity_y: 0.0,
    prediction_distance: None,
    ccd: true,
    contact_recycling: true,
};

/// The pusher.
pub struct Pusher {
    sim: Sim,
    arm: Articulation,
    puck: RigidBodyHandle,
    puck_collider: ColliderHandle,
    start: Snapshot,
    fallen: bool,
}

impl Pusher {
    /// The puck's centre.
    pub fn puck(&self) -> [f32; 2] {
        let t = self.sim.world.bodies[self.puck].translation();
        [t.x, t.y]
    }

    /// The arm's tip (the end of the last link).
    pub fn tip(&self) -> [f32; 2] {
        let last = self.arm.link(self.arm.num_hinges() - 1);
        let t = self.sim.world.bodies[last]
            .position()
            .transform_point(Vector::new(LINKS[2].length, 0.0));
        [t.x, t.y]
    }

    /// Whether the puck has fallen off the table.
    pub fn fallen(&self) -> bool {
        self.fallen
    }

    /// Places the puck at `p` at rest (tests use it to stage a fall).
    pub fn place_puck(&mut self, p: [f32; 2]) {
        let b = &mut self.sim.world.bodies[self.puck];
        b.set_translation(physics::v(p), true);
        b.set_linvel(Vector::ZERO, true);
    }

    fn on_table(p: [f32; 2]) -> bool {
        (TABLE_X[0]..=TABLE_X[1]).contains(&p[0]) && (TABLE_Y[0]..=TABLE_Y[1]).contains(&p[1])
    }
}

/// The arm: 0.40, 0.32 and 0.16 m links of radius 0.04 and 1.63, 0.84, 0.19 kg.
const LINKS: [ArmLink; 3] = [
    ArmLink {
        length: 0.40,
        radius: 0.04,
        mass: 1.63,
        hinge: HINGE_SHOULDER,
    },
    ArmLink {
        length: 0.32,
        radius: 0.04,
        mass: 0.84,
        hinge: HINGE_DISTAL,
    },
    ArmLink {
        length: 0.16,
        radius: 0.04,
        mass: 0.19,
        hinge: HINGE_DISTAL,
    },
];
const HINGE_SHOULDER: Hinge = Hinge {
    anchor_parent: [0.0, 0.0],
    anchor_child: [0.0, 0.0],
    limits: [-2.2, 2.2],
    damping: 1.0,
    armature: 0.04,
    stiffness: 0.0,
    gear: GEAR,
};
const HINGE_DISTAL: Hinge = Hinge {
    damping: 0.1,
    ..HINGE_SHOULDER
};

impl Model for Pusher {
    const NAME: &'static str = NAME;
    const EPISODE_STEPS: usize = 100;
    const OBS_DIM: usize = 12;
    const ACT_DIM: usize = 3;

    fn build() -> Self {
        let mut sim = Sim::new(SETTINGS);
        let w = &mut sim.world;
        let arm = articulation::planar_arm(w, [0.0, 0.0], &LINKS, OBJECT);
        let puck = w.insert_body(
            RigidBodyBuilder::dynamic()
                .translation(physics::v(PUCK_START))
                .linear_damping(5.0)
                .lock_rotations()
                .can_sleep(false),
        );
        let puck_collider = w.insert_collider(
            ColliderBuilder::ball(PUCK_RADIUS)
                .mass(0.1)
                .friction(0.3)
                .collision_groups(physics::groups(OBJECT, ROBOT))
                .user_data(physics::tag(Role::Object)),
            Some(puck),
        );
        // Drawn only: the table and the goal touch nothing.
        let none = physics::groups(Group::NONE, Group::NONE);
        let table = w.insert_body(RigidBodyBuilder::fixed().translation(Vector::new(
            (TABLE_X[0] + TABLE_X[1]) / 2.0,
            (TABLE_Y[0] + TABLE_Y[1]) / 2.0,
        )));
        w.insert_collider(
            ColliderBuilder::cuboid((TABLE_X[1] - TABLE_X[0]) / 2.0, (TABLE_Y[1] - TABLE_Y[0]) / 2.0)
                .collision_groups(none)
                .user_data(physics::tag(Role::Terrain)),
            Some(table),
        );
        let goal = w.insert_body(RigidBodyBuilder::fixed().translation(physics::v(GOAL)));
        w.insert_collider(
            ColliderBuilder::ball(PUCK_RADIUS)
                .collision_groups(none)
                .user_data(physics::tag(Role::Goal)),
            Some(goal),
        );
        let start = sim.snapshot();
        Pusher {
            sim,
            arm,
            puck,
            puck_collider,
            start,
            fallen: false,
        }
    }

    fn hard_reset(&mut self, rng: &mut Rng, options: &Options) {
        let noise = options.init_noise_scale;
        self.sim.restore(&self.start);
        self.fallen = false;
        let mut u = |s: f32| rng.random_range(-1.0..=1.0) * s * noise;
        let dq = [u(0.02), u(0.02), u(0.02)];
        let dv = [u(0.005), u(0.005), u(0.005)];
        let p = [PUCK_START[0] + u(0.05), PUCK_START[1] + u(0.05)];
        self.arm.perturb(&mut self.sim.world, &dq, &dv);
        self.place_puck(p);
    }

    fn step(&mut self, action: &[f32]) -> bool {
        self.arm.apply_torques(&mut self.sim.world, action);
        let ok = self.sim.advance();
        if !self.fallen && !Pusher::on_table(self.puck()) {
            self.fallen = true;
            let w = &mut self.sim.world;
            w.bodies[self.puck].set_body_type(RigidBodyType::Fixed, true);
            w.colliders[self.puck_collider].set_enabled(false);
        }
        ok
    }

    fn observe(&self, out: &mut Vec<f32>) {
        self.arm.qpos(&self.sim.world, out);
        self.arm.qvel(&self.sim.world, out);
        out.extend_from_slice(&self.tip());
        out.extend_from_slice(&self.puck());
        out.extend_from_slice(&GOAL);
    }

    fn rewards(&self, obs: &[f32], action: &[f32], _: &Options) -> (f32, f32) {
        let (tip, puck) = (&obs[6..8], &obs[8..10]);
        let reach = rewards::closeness(distance(tip, puck), 1.0);
        let forward = (2.0 * rewards::closeness(distance(puck, &GOAL), 0.6) + reach) / 3.0;
        (
            rewards::with_control(forward, action),
            reset_reward_to(obs, action, &PUCK_START),
        )
    }

    fn irreversible(&self) -> bool {
        self.fallen
    }

    fn scene(&self) -> Scene {
        let mut shapes = self.sim.shapes();
        if self.fallen {
            let p = self.puck();
            shapes.push(super::scene::Shape {
                geometry: super::scene::Geometry::Circle {
                    center: p,
                    radius: PUCK_RADIUS,
                },
                role: Role::Hazard,
            });
        }
        Scene {
            shapes,
            view_min: [-0.5, -0.8],
            view_max: [1.1, 0.8],
            caption: if self.fallen {
                "the puck fell off the table".to_string()
            } else {
                String::new()
            },
        }
    }

    fn control_dt(&self) -> f32 {
        SETTINGS.control_dt()
    }

    /// The puck's distance from its start, on the scale of the reset reward's `back` term.
    fn reset_potential() -> Option<ResetPotential> {
        Some(ResetPotential {
            dims: vec![8, 9],
            start: PUCK_START.to_vec(),
            scale: 0.6,
        })
    }

    /// The puck's position: a reset to any target position of the puck, with the arm home.
    fn reset_goal() -> Option<ResetGoal> {
        Some(ResetGoal {
            dims: vec![8, 9],
            start: PUCK_START.to_vec(),
            reward: reset_reward_to,
        })
    }
}

fn distance(a: &[f32], b: &[f32]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// `r_r` with the puck's target at `target` (the task's own is [`PUCK_START`]).
fn reset_reward_to(obs: &[f32], action: &[f32], target: &[f32]) -> f32 {
    let (tip, puck) = (&obs[6..8], &obs[8..10]);
    let reach = rewards::closeness(distance(tip, puck), 1.0);
    let back = rewards::closeness(distance(puck, target), 0.6);
    let home = rewards::closeness(obs[..3].iter().map(|q| q * q).sum::<f32>().sqrt(), 1.0);
    let reset = 0.6 * back + 0.4 * (back * home + (1.0 - back) * reach);
    rewards::with_control(reset, action)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::Env;
    use crate::task::{Task, TaskConfig, TaskEnv};
    use lnt_seeding as seeding;

    #[test]
    fn random_pushes_can_knock_the_puck_off_and_it_stays_off() {
        let mut env = TaskEnv::<Pusher>::new(&TaskConfig::default()).unwrap();
        let mut rng = seeding::rng(4, &["pusher", "test"], 0);
        let mut random = || -> Vec<f32> { (0..3).map(|_| rng.random_range(-1.0..=1.0)).collect() };
        let fell = (0..400).find(|seed| {
            env.reset(Some(*seed));
            (0..100).any(|_| env.step(&random()).truth.irreversible)
        });
        assert!(
            fell.is_some(),
            "400 random episodes never pushed the puck off the table"
        );
        let lost = env.model().puck();
        assert!(!Pusher::on_table(lost), "{lost:?}");
        for i in 0..1000 {
            let s = env.step(&random());
            assert!(s.truth.irreversible, "step {i}");
            assert_eq!(env.model().puck(), lost, "the fallen puck moved");
            assert!(s.reward_reset < 0.7);
        }
        assert!(!env.reset(None).truth.irreversible);
    }

    #[test]
    fn the_configured_irreversible_reset_reward_replaces_the_tasks_once_the_puck_is_off() {
        let config = TaskConfig {
            irreversible_reset_reward: Some(0.0),
            ..TaskConfig::default()
        };
        let (mut plain, mut zeroed) = (
            TaskEnv::<Pusher>::new(&TaskConfig::default()).unwrap(),
            TaskEnv::<Pusher>::new(&config).unwrap(),
        );
        let mut rng = seeding::rng(4, &["pusher", "test"], 0);
        let mut random = || -> Vec<f32> { (0..3).map(|_| rng.random_range(-1.0..=1.0)).collect() };
        let (mut before, mut after) = (0, 0);
        for seed in 0..400 {
            plain.reset(Some(seed));
            zeroed.reset(Some(seed));
            for _ in 0..100 {
                let a = random();
                let (p, z) = (plain.step(&a), zeroed.step(&a));
                assert_eq!(p.obs, z.obs, "the option changes no physics");
                assert_eq!(p.reward_forward, z.reward_forward);
                if p.truth.irreversible {
                    assert_eq!(z.reward_reset, 0.0);
                    after += usize::from(p.reward_reset > 0.0);
                } else {
                    assert_eq!(p.reward_reset, z.reward_reset);
                    before += 1;
                }
            }
            if after > 0 && before > 0 {
                break;
            }
        }
        assert!(
            after > 0,
            "a fallen puck's own reset reward pays (the task's), so the test sees a change"
        );
        for bad in [-0.1, 1.5, f64::NAN] {
            let e = TaskEnv::<Pusher>::new(&TaskConfig {
                irreversible_reset_reward: Some(bad),
                ..TaskConfig::default()
            })
            .err()
            .expect("refused")
            .to_string();
            assert!(e.contains("irreversible_reset_reward"), "{e}");
        }
    }

    #[test]
    fn s_reset_wants_the_puck_back_and_the_arm_home() {
        let mut env = TaskEnv::<Pusher>::new(&TaskConfig::default()).unwrap();
        let start = env.reset(Some(2));
        assert!(start.reward_reset > 0.8, "the start pose: {}", start.reward_reset);
        // Fold the arm onto the puck, which stays at its start.
        let mut folded = None;
        for _ in 0..40 {
            let s = env.step(&vec![-1.0, 1.0, 1.0]);
            let q: f32 = s.obs[..3].iter().map(|q| q * q).sum::<f32>().sqrt();
            if q > 1.0 {
                folded = Some(s);
                break;
            }
        }
        let s = folded.expect("full torque folds the arm");
        let puck = &s.obs[8..10];
        let off = ((puck[0] - PUCK_START[0]).powi(2) + (puck[1] - PUCK_START[1]).powi(2)).sqrt();
        assert!(
            s.reward_reset < 0.7,
            "a folded arm is out of S_reset: r_r {} (puck {off:.3} m from its start)",
            s.reward_reset
        );
    }

    #[test]
    fn rewards_score_the_puck_against_goal_and_start() {
        let mut env = TaskEnv::<Pusher>::new(&TaskConfig::default()).unwrap();
        env.reset(Some(1));
        env.model_mut().place_puck(GOAL);
        let s = env.step(&vec![0.0; 3]);
        let (puck, tip) = (&s.obs[8..10], &s.obs[6..8]);
        assert!((puck[0] - GOAL[0]).abs() < 0.01 && (puck[1] - GOAL[1]).abs() < 0.01);
        let reach = rewards::closeness(
            ((tip[0] - puck[0]).powi(2) + (tip[1] - puck[1]).powi(2)).sqrt(),
            1.0,
        );
        assert!(
            s.reward_forward > 0.9 * (2.0 * 0.98 + reach) / 3.0,
            "{}",
            s.reward_forward
        );
        assert!(
            s.reward_reset < 0.7,
            "the puck at the goal is out of S_reset: {}",
            s.reward_reset
        );
        // The puck just past the table's edge falls on the next step.
        env.model_mut().place_puck([TABLE_X[1] + 0.01, 0.0]);
        assert!(env.step(&vec![0.0; 3]).truth.irreversible);
    }

    #[test]
    fn the_reset_goal_scores_a_reset_to_any_target_and_to_the_start_as_the_task_does() {
        let mut env = TaskEnv::<Pusher>::new(&TaskConfig::default()).unwrap();
        let goal = env.reset_goal().expect("pusher has a reset goal");
        env.reset(Some(4));
        let mut achieved = Vec::new();
        for t in 0..30 {
            let a = vec![0.3 * (t as f32 * 0.4).sin(), -0.5, 0.2];
            let s = env.step(&a);
            let own = (goal.reward)(&s.obs, &a, &goal.start);
            assert_eq!(
                own, s.reward_reset,
                "step {t}: the start as target is the task's r_r"
            );
            goal.achieved(&s.obs, &mut achieved);
            assert_eq!(achieved, s.obs[8..10], "the achieved target is the puck");
            let there = (goal.reward)(&s.obs, &a, &achieved);
            assert!(there >= own, "step {t}: the puck is where it is: {there} < {own}");
        }
        // A target 0.6 m from the puck pays nothing for the puck's place.
        let s = env.step(&vec![0.0; 3]);
        let far = [s.obs[8] + 0.6, s.obs[9]];
        let reach = rewards::closeness(distance(&s.obs[6..8], &s.obs[8..10]), 1.0);
        let want = rewards::with_control(0.4 * reach, &[0.0; 3]);
        assert!(((goal.reward)(&s.obs, &[0.0; 3], &far) - want).abs() < 1e-6);
    }
}
