//! Ball in cup (dm_control's geometry, side view): a cup on an actuated carriage, a ball on a
//! 0.3 m string tied under it. Swinging the ball into the cup is the forward task; the reset
//! task brings it back to hanging still. Fully reversible. Rewards and start distribution:
//! [`super::spec`].

use super::physics::{self, OBJECT, ROBOT, Settings, Sim, Snapshot};
use super::rewards;
use super::scene::{Role, Scene};
use super::task::{Model, Options};
use lnt_seeding::Rng;
use rand::Rng as _;
use rapier2d::prelude::*;

/// The registry name.
pub const NAME: &str = "ball_in_cup";
/// The cup's rest position (its origin, the rim's centre; m).
pub const CUP_HOME: [f32; 2] = [0.0, 0.6];
/// The string's length (m), from the cup's knot to the ball's centre.
pub const STRING: f32 = 0.3;
/// The knot under the cup, in the cup's frame.
pub const KNOT: [f32; 2] = [0.0, -0.108];
/// The ball's radius (m).
pub const BALL_RADIUS: f32 = 0.025;
/// Mass of the cup and of the ball (kg).
pub const MASS: f32 = 0.065;
/// The carriage: force = GEAR·a − STIFFNESS·(p − home) − DAMPING·v, plus the cup's weight.
pub const GEAR: f32 = 5.0;
/// The carriage's spring (N/m).
pub const STIFFNESS: f32 = 20.0;
/// The carriage's damping (N·s/m).
pub const DAMPING: f32 = 3.0;

/// 4 × 0.005 s rapier steps per env step (dm_control's 0.02 s control step), four solver
/// iterations: coarser steps push the ball into the 1.6 cm cup wall (`docs/design/rapier.md`).
pub const SETTINGS: Settings = Settings {
    dt: 0.005,
    substeps: 4,
    solver_iterations: 4,
    static_contact_hz: 480.0,
    gravity_y: -9.81,
    prediction_distance: None,
    ccd: true,
    contact_recycling: true,
};

/// The cup's wall, as capsules through dm_control's outline (cup frame).
const WALL: [[f32; 2]; 6] = [
    [-0.05, 0.0],
    [-0.05, -0.075],
    [-0.025, -0.1],
    [0.025, -0.1],
    [0.05, -0.075],
    [0.05, 0.0],
];

/// The ball in cup.
pub struct BallInCup {
    sim: Sim,
    cup: RigidBodyHandle,
    ball: RigidBodyHandle,
    start: Snapshot,
    /// The observation of the ball hanging still under the cup at rest.
    hanging: Vec<f32>,
}

impl BallInCup {
    /// Whether the ball is in the cup: its centre inside dm_control's target box shrunk by the
    /// ball's radius (|dx| < 0.025, -0.075 < dy < -0.025 from the cup's origin).
    pub fn in_cup(obs: &[f32]) -> bool {
        let (dx, dy) = (obs[2] - obs[0], obs[3] - obs[1]);
        dx.abs() < 0.025 && dy > -0.075 && dy < -0.025
    }

    /// The observation of the resting state the reset task aims for.
    pub fn hanging(&self) -> &[f32] {
        &self.hanging
    }

    /// Puts the ball at `offset` from the cup's origin, at rest with the cup (tests use it).
    pub fn place_ball(&mut self, offset: [f32; 2]) {
        let c = self.sim.world.bodies[self.cup].translation();
        let b = &mut self.sim.world.bodies[self.ball];
        b.set_translation(Vector::new(c.x + offset[0], c.y + offset[1]), true);
        b.set_linvel(Vector::ZERO, true);
    }

    fn carriage(world: &mut PhysicsWorld, cup: RigidBodyHandle, action: [f32; 2]) {
        let b = &mut world.bodies[cup];
        let (p, v) = (b.translation(), b.linvel());
        let home = physics::v(CUP_HOME);
        let f = physics::v(action) * GEAR - (p - home) * STIFFNESS - v * DAMPING
            + Vector::new(0.0, MASS * -SETTINGS.gravity_y);
        b.reset_forces(true);
        b.add_force(f, true);
    }
}

impl Model for BallInCup {
    const NAME: &'static str = NAME;
    const EPISODE_STEPS: usize = 1000;
    const OBS_DIM: usize = 8;
    const ACT_DIM: usize = 2;

    fn build() -> Self {
        let mut sim = Sim::new(SETTINGS);
        let w = &mut sim.world;
        let mass = |m| MassProperties::new(Vector::ZERO, m, m * 1e-4);
        let cup = w.insert_body(
            RigidBodyBuilder::dynamic()
                .translation(physics::v(CUP_HOME))
                .lock_rotations()
                .can_sleep(false)
                .additional_mass_properties(mass(MASS)),
        );
        for pair in WALL.windows(2) {
            let c = physics::capsule_collider(pair[0], pair[1], 0.008, Role::Robot)
                .collision_groups(physics::groups(ROBOT, OBJECT));
            w.insert_collider(c, Some(cup));
        }
        let hang = [CUP_HOME[0] + KNOT[0], CUP_HOME[1] + KNOT[1] - STRING];
        let ball = w.insert_body(
            RigidBodyBuilder::dynamic()
                .translation(physics::v(hang))
                .lock_rotations()
                .ccd_enabled(true)
                .can_sleep(false),
        );
        w.insert_collider(
            ColliderBuilder::ball(BALL_RADIUS)
                .mass(MASS)
                .collision_groups(physics::groups(OBJECT, ROBOT))
                .user_data(physics::tag(Role::Object)),
            Some(ball),
        );
        let rope = RopeJointBuilder::new(STRING).local_anchor1(physics::v(KNOT));
        w.insert_impulse_joint(cup, ball, rope);
        // Let the carriage settle under the ball's weight: that is the start pose.
        for _ in 0..200 {
            sim.advance_with(|w| BallInCup::carriage(w, cup, [0.0, 0.0]));
        }
        for h in [cup, ball] {
            sim.world.bodies[h].set_linvel(Vector::ZERO, true);
        }
        let mut env = BallInCup {
            start: sim.snapshot(),
            sim,
            cup,
            ball,
            hanging: Vec::new(),
        };
        let mut hanging = Vec::new();
        env.observe(&mut hanging);
        env.hanging = hanging;
        env
    }

    fn hard_reset(&mut self, rng: &mut Rng, options: &Options) {
        let noise = options.init_noise_scale;
        self.sim.restore(&self.start);
        let mut u = |s: f32| rng.random_range(-1.0..=1.0) * s * noise;
        let shift = Vector::new(u(0.02), u(0.02));
        let swing = Vector::new(u(0.02), 0.0);
        let w = &mut self.sim.world;
        for (h, extra) in [(self.cup, Vector::ZERO), (self.ball, swing)] {
            let b = &mut w.bodies[h];
            let t = b.translation() + shift + extra;
            b.set_translation(t, true);
            b.set_linvel(Vector::new(u(0.01), u(0.01)), true);
        }
    }

    fn step(&mut self, action: &[f32]) -> bool {
        let (cup, a) = (self.cup, [action[0], action[1]]);
        self.sim.advance_with(|w| BallInCup::carriage(w, cup, a))
    }

    fn observe(&self, out: &mut Vec<f32>) {
        let b = &self.sim.world.bodies;
        let (c, ball) = (&b[self.cup], &b[self.ball]);
        let (pc, pb) = (c.translation(), ball.translation());
        let (vc, vb) = (c.linvel(), ball.linvel());
        out.extend_from_slice(&[
            pc.x - CUP_HOME[0],
            pc.y - CUP_HOME[1],
            pb.x - CUP_HOME[0],
            pb.y - CUP_HOME[1],
            vc.x,
            vc.y,
            vb.x,
            vb.y,
        ]);
    }

    fn rewards(&self, obs: &[f32], action: &[f32], _: &Options) -> (f32, f32) {
        let inside = if BallInCup::in_cup(obs) { 1.0 } else { 0.0 };
        let dist: f32 = obs
            .iter()
            .zip(&self.hanging)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f32>()
            .sqrt();
        let forward = rewards::with_control(inside, action);
        let reset = rewards::with_control(rewards::closeness(dist, 1.0), action);
        (forward, reset)
    }

    fn irreversible(&self) -> bool {
        false
    }

    fn scene(&self) -> Scene {
        let b = &self.sim.world.bodies;
        let knot = b[self.cup].position().transform_point(physics::v(KNOT));
        let ball = b[self.ball].translation();
        let mut shapes = self.sim.shapes();
        shapes.push(super::scene::Shape {
            geometry: super::scene::Geometry::Segment {
                a: [knot.x, knot.y],
                b: [ball.x, ball.y],
            },
            role: Role::Goal,
        });
        Scene {
            shapes,
            view_min: [-0.45, 0.05],
            view_max: [0.45, 0.95],
            caption: String::new(),
        }
    }

    fn control_dt(&self) -> f32 {
        SETTINGS.control_dt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::Env;
    use crate::task::{TaskConfig, TaskEnv};

    #[test]
    fn a_ball_in_the_cup_earns_the_forward_reward_and_stays() {
        let mut env = TaskEnv::<BallInCup>::new(&TaskConfig::default()).unwrap();
        env.reset(Some(1));
        env.model_mut().place_ball([0.0, -0.06]);
        for i in 0..50 {
            let s = env.step(&vec![0.0; 2]);
            assert!(
                BallInCup::in_cup(&s.obs),
                "the ball left the cup at step {i}: {:?}",
                s.obs
            );
            assert!(s.reward_forward >= 0.9 && s.reward_reset < 0.7);
        }
    }

    #[test]
    fn hanging_still_is_the_reset_target_and_swinging_is_not() {
        let mut env = TaskEnv::<BallInCup>::new(&TaskConfig {
            init_noise_scale: Some(0.0),
            ..Default::default()
        })
        .unwrap();
        let r = env.reset(Some(1));
        assert_eq!(r.obs, env.model().hanging());
        assert_eq!(r.reward_reset, 1.0);
        let hanging = env.model().hanging();
        assert!(
            (hanging[3] - hanging[1] - (KNOT[1] - STRING)).abs() < 0.01,
            "{hanging:?}"
        );
        // The string holds: after hard shaking the ball is never much farther than its length.
        let mut worst = 0.0f32;
        for i in 0..400 {
            let a = if (i / 10) % 2 == 0 {
                vec![1.0, 1.0]
            } else {
                vec![-1.0, -1.0]
            };
            let s = env.step(&a);
            let (dx, dy) = (s.obs[2] - s.obs[0] - KNOT[0], s.obs[3] - s.obs[1] - KNOT[1]);
            worst = worst.max((dx * dx + dy * dy).sqrt());
        }
        assert!(worst < STRING + 0.01, "the string stretched to {worst}");
        let s = env.step(&vec![0.0; 2]);
        assert!(
            s.reward_reset < 0.7,
            "a swinging ball is outside S_reset: {}",
            s.reward_reset
        );
        assert!(!s.truth.irreversible);
    }
}
