//! Cliff cheetah: gym's planar half cheetah (its `half_cheetah.xml`: geometry, masses scaled to
//! its `settotalmass` of 14 kg, joint damping, stiffness, armature 0.1, gears, friction 0.4) on a
//! platform that ends in a cliff 14 m ahead, above a walled pit it cannot leave. Rewards and
//! start distribution: [`super::spec`].

use super::articulation::Hinge;
use super::legged::{Legged, LeggedSpec, LinkSpec};
use super::physics::{self, Settings};
use super::rewards::{self, ResetPotential};
use super::scene::Scene;
use super::task::{Model, Options};
use lnt_seeding::Rng;

/// The registry name.
pub const NAME: &str = "cliff_cheetah";
/// Where the platform ends (m).
pub const CLIFF_X: f32 = 14.0;
/// The torso's start height (m).
pub const START_Y: f32 = 0.7;

/// The cheetah's physics: 5 × 0.01 s rapier steps per env step, one solver iteration, static
/// contacts at 480 Hz (`docs/design/rapier.md`). No CCD: every terrain box is at least 1 m thick
/// and no link moves more than ~0.15 m in a rapier step, so nothing can tunnel; speculative
/// contacts stop the impacts (the tests bound the penetration). No contact recycling: the cheetah
/// never rests, so rapier's reuse of barely-moved contacts bought nothing but its bookkeeping and
/// stale contacts.
pub const SETTINGS: Settings = Settings {
    dt: 0.01,
    substeps: 5,
    solver_iterations: 1,
    static_contact_hz: 480.0,
    gravity_y: -9.81,
    prediction_distance: None,
    ccd: false,
    contact_recycling: false,
};

/// A MuJoCo capsule `(pos, axisangle about y, half length)` as endpoints in rapier's frame.
fn geom(pos: [f32; 2], angle: f32, half: f32) -> ([f32; 2], [f32; 2], f32) {
    let (a, b) = physics::capsule_ends(pos, [angle.sin(), angle.cos()], half);
    (a, b, 0.046)
}

/// A cheetah hinge: MuJoCo turns about +y, which is clockwise here, so the limits flip and the
/// gear is negated (a positive action turns the joint the way MuJoCo's does).
fn hinge(pos: [f32; 2], range: [f32; 2], damping: f32, stiffness: f32, gear: f32) -> Hinge {
    Hinge {
        anchor_parent: pos,
        anchor_child: [0.0, 0.0],
        limits: [-range[1], -range[0]],
        damping,
        armature: 0.1,
        stiffness,
        gear: -gear,
    }
}

/// The robot and terrain of gym's `half_cheetah.xml`.
pub fn spec() -> LeggedSpec {
    let link = |parent, pos, capsule, h| LinkSpec {
        parent: Some(parent),
        pos,
        capsules: vec![capsule],
        hinge: Some(h),
        friction: None,
    };
    LeggedSpec {
        links: vec![
            LinkSpec {
                parent: None,
                pos: [0.0, START_Y],
                capsules: vec![([-0.5, 0.0], [0.5, 0.0], 0.046), geom([0.6, 0.1], 0.87, 0.15)],
                hinge: None,
                friction: None,
            },
            link(
                0,
                [-0.5, 0.0],
                geom([0.1, -0.13], -3.8, 0.145),
                hinge([-0.5, 0.0], [-0.52, 1.05], 6.0, 240.0, 120.0),
            ),
            link(
                1,
                [0.16, -0.25],
                geom([-0.14, -0.07], -2.03, 0.15),
                hinge([0.16, -0.25], [-0.785, 0.785], 4.5, 180.0, 90.0),
            ),
            link(
                2,
                [-0.28, -0.14],
                geom([0.03, -0.097], -0.27, 0.094),
                hinge([-0.28, -0.14], [-0.4, 0.785], 3.0, 120.0, 60.0),
            ),
            link(
                0,
                [0.5, 0.0],
                geom([-0.07, -0.12], 0.52, 0.133),
                hinge([0.5, 0.0], [-1.0, 0.7], 4.5, 180.0, 120.0),
            ),
            link(
                4,
                [-0.14, -0.24],
                geom([0.065, -0.09], -0.6, 0.106),
                hinge([-0.14, -0.24], [-1.2, 0.87], 3.0, 120.0, 60.0),
            ),
            link(
                5,
                [0.13, -0.18],
                geom([0.045, -0.07], -0.6, 0.07),
                hinge([0.13, -0.18], [-0.5, 0.5], 1.5, 60.0, 30.0),
            ),
        ],
        cliff_x: CLIFF_X,
        friction: 0.4,
        flip_angles: true,
        z_from_start: true,
        total_mass: Some(14.0),
    }
}

/// The cliff cheetah.
pub struct CliffCheetah {
    body: Legged,
}

impl CliffCheetah {
    /// The robot and its world.
    pub fn legged(&self) -> &Legged {
        &self.body
    }

    /// The robot and its world, mutably.
    pub fn legged_mut(&mut self) -> &mut Legged {
        &mut self.body
    }
}

/// Standing: the torso is not upside down (|pitch| < 90°).
fn standing(pitch: f32) -> f32 {
    if pitch.cos() > 0.0 { 1.0 } else { 0.0 }
}

impl Model for CliffCheetah {
    const NAME: &'static str = NAME;
    const EPISODE_STEPS: usize = 500;
    const OBS_DIM: usize = 18;
    const ACT_DIM: usize = 6;
    const MOVABLE_START: bool = true;

    fn build() -> Self {
        CliffCheetah {
            body: Legged::build(spec(), SETTINGS),
        }
    }

    fn hard_reset(&mut self, rng: &mut Rng, options: &Options) {
        let noise = options.init_noise_scale;
        self.body
            .hard_reset(rng, options.start_x, 0.1 * noise, 0.1 * noise);
    }

    fn step(&mut self, action: &[f32]) -> bool {
        self.body.step(action)
    }

    fn observe(&self, out: &mut Vec<f32>) {
        self.body.observe(out, f32::INFINITY);
    }

    fn rewards(&self, obs: &[f32], action: &[f32], options: &Options) -> (f32, f32) {
        let (x, pitch, vx) = (obs[0], obs[2], obs[9]);
        let stand = standing(pitch);
        let run = (vx / 10.0).clamp(0.0, 1.0);
        let forward = rewards::with_control(run * stand, action);
        let location = rewards::location(x, CLIFF_X, options.reset_location);
        let reset = rewards::with_control(location * stand, action);
        (forward, reset)
    }

    fn irreversible(&self) -> bool {
        self.body.in_pit()
    }

    fn scene(&self) -> Scene {
        self.body.scene(2.5, [-2.3, 1.4])
    }

    fn control_dt(&self) -> f32 {
        SETTINGS.control_dt()
    }

    /// `x` from 0 to the cliff edge (the linear part of the reset location).
    fn reset_potential() -> Option<ResetPotential> {
        Some(ResetPotential {
            dims: vec![0],
            start: vec![0.0],
            scale: CLIFF_X,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lnt_seeding as seeding;
    use rand::Rng as _;

    /// Random actions from the start pose and, every third episode, running at 4 m/s 1.5 m
    /// before the edge (falls into the pit, flips): no capsule sinks into the terrain by its own
    /// thickness, and overlaps beyond 1 cm (impacts, undone over the next steps) stay rare.
    #[test]
    fn the_cheetah_never_sinks_into_the_terrain() {
        let mut cheetah = CliffCheetah::build();
        let mut rng = seeding::rng(1, &["sink"], 0);
        let (episodes, steps) = (24, 500);
        let (mut deepest, mut over_1cm, mut falls) = (0.0f32, 0, 0);
        for episode in 0..episodes {
            let body = &mut cheetah.body;
            if episode % 3 == 2 {
                body.hard_reset(&mut rng, CLIFF_X - 1.5, 0.1, 0.1);
                let mut dv = [0.0; 9];
                dv[0] = 4.0;
                body.robot.perturb(&mut body.sim.world, &[0.0; 9], &dv);
            } else {
                body.hard_reset(&mut rng, 0.0, 0.1, 0.1);
            }
            for _ in 0..steps {
                let a: Vec<f32> = (0..6).map(|_| rng.random_range(-1.0..=1.0)).collect();
                assert!(cheetah.step(&a), "the physics broke");
                let p = cheetah.body.terrain_penetration();
                deepest = deepest.max(p);
                over_1cm += usize::from(p > 0.01);
            }
            falls += usize::from(cheetah.irreversible());
        }
        let thickness = 2.0 * 0.046;
        assert!(deepest < thickness, "a capsule sank {deepest} m into the terrain");
        let share = over_1cm as f64 / f64::from(episodes * steps);
        assert!(
            share < 0.01,
            "{:.2}% of steps overlap by more than 1 cm",
            100.0 * share
        );
        assert!(deepest > 0.0, "the feet never touched the ground");
        assert!(falls >= 4, "only {falls} of 8 runs at the edge fell into the pit");
    }
}
