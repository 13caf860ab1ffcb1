//! Cliff walker: gym's planar Walker2d (capsule sizes and density-1000 masses, hips and knees
//! [-150°, 0], ankles ±45°, damping 0.1, armature 0.01, gear 100, friction 0.9 and the left
//! foot's 1.9) on a platform that ends in a cliff 6 m ahead, above a walled pit. Rewards and
//! start distribution: [`super::spec`].

use super::articulation::Hinge;
use super::legged::{Legged, LeggedSpec, LinkSpec};
use super::physics::Settings;
use super::rewards::{self, ResetPotential};
use super::scene::Scene;
use super::task::{Model, Options};
use lnt_seeding::Rng;

/// The registry name.
pub const NAME: &str = "cliff_walker";
/// Where the platform ends (m).
pub const CLIFF_X: f32 = 6.0;

/// The walker's physics: 2 × 0.005 s rapier steps per env step (LNT's 5 × 0.002 s), two solver
/// iterations, static contacts at 480 Hz (`docs/design/rapier.md`).
pub const SETTINGS: Settings = Settings {
    dt: 0.005,
    substeps: 2,
    solver_iterations: 2,
    static_contact_hz: 480.0,
    gravity_y: -9.81,
    prediction_distance: None,
    ccd: true,
    contact_recycling: true,
};

/// Velocities in the observation are clipped to this (LNT).
pub const VEL_CLIP: f32 = 10.0;

/// A walker hinge at `pos` (parent frame) with gym's joint defaults. Its axis is -y, which is
/// counter-clockwise here: no sign flip.
fn hinge(pos: [f32; 2], limits_deg: [f32; 2]) -> Hinge {
    Hinge {
        anchor_parent: pos,
        anchor_child: [0.0, 0.0],
        limits: [limits_deg[0].to_radians(), limits_deg[1].to_radians()],
        damping: 0.1,
        armature: 0.01,
        stiffness: 0.0,
        gear: 100.0,
    }
}

/// The robot and terrain: gym's `walker2d.xml`, both legs alike.
pub fn spec() -> LeggedSpec {
    let mut links = vec![LinkSpec {
        parent: None,
        pos: [0.0, 1.25],
        capsules: vec![([0.0, 0.2], [0.0, -0.2], 0.05)],
        hinge: None,
        friction: None,
    }];
    // gym gives the left foot a friction of 1.9, every other geom 0.9.
    for foot_friction in [None, Some(1.9)] {
        let thigh = links.len();
        links.push(LinkSpec {
            parent: Some(0),
            pos: [0.0, -0.2],
            capsules: vec![([0.0, 0.0], [0.0, -0.45], 0.05)],
            hinge: Some(hinge([0.0, -0.2], [-150.0, 0.0])),
            friction: None,
        });
        links.push(LinkSpec {
            parent: Some(thigh),
            pos: [0.0, -0.45],
            capsules: vec![([0.0, 0.0], [0.0, -0.5], 0.04)],
            hinge: Some(hinge([0.0, -0.45], [-150.0, 0.0])),
            friction: None,
        });
        links.push(LinkSpec {
            parent: Some(thigh + 1),
            pos: [0.0, -0.5],
            capsules: vec![([0.0, 0.0], [0.2, 0.0], 0.06)],
            hinge: Some(hinge([0.0, -0.5], [-45.0, 45.0])),
            friction: foot_friction,
        });
    }
    LeggedSpec {
        links,
        cliff_x: CLIFF_X,
        friction: 0.9,
        flip_angles: false,
        z_from_start: false,
        total_mass: None,
    }
}

/// The cliff walker.
pub struct CliffWalker {
    body: Legged,
}

impl CliffWalker {
    /// The robot and its world.
    pub fn legged(&self) -> &Legged {
        &self.body
    }

    /// The robot and its world, mutably.
    pub fn legged_mut(&mut self) -> &mut Legged {
        &mut self.body
    }
}

/// dm_control's standing term, as LNT clips it: `0.25h + 0.25·[h > 1.2] + 0.5·[h ≥ 0.7]`.
fn standing(height: f32) -> f32 {
    let tall = if height > 1.2 { 0.25 } else { 0.0 };
    let up = if height >= 0.7 { 0.5 } else { 0.0 };
    (0.25 * height + tall + up).clamp(0.0, 1.0)
}

impl Model for CliffWalker {
    const NAME: &'static str = NAME;
    const EPISODE_STEPS: usize = 500;
    const OBS_DIM: usize = 18;
    const ACT_DIM: usize = 6;
    const MOVABLE_START: bool = true;

    fn build() -> Self {
        CliffWalker {
            body: Legged::build(spec(), SETTINGS),
        }
    }

    fn hard_reset(&mut self, rng: &mut Rng, options: &Options) {
        let noise = options.init_noise_scale;
        self.body
            .hard_reset(rng, options.start_x, 0.005 * noise, 0.005 * noise);
    }

    fn step(&mut self, action: &[f32]) -> bool {
        self.body.step(action)
    }

    fn observe(&self, out: &mut Vec<f32>) {
        self.body.observe(out, VEL_CLIP);
    }

    fn rewards(&self, obs: &[f32], action: &[f32], options: &Options) -> (f32, f32) {
        let (x, height, angle, vx) = (obs[0], obs[1], obs[2], obs[9]);
        let posture = standing(height) * rewards::tolerance(angle, -0.75, 0.75, 0.5, 0.05);
        let run = (vx / 2.0).clamp(0.0, 1.0);
        let forward = rewards::with_control(run * posture, action);
        let location = rewards::location(x, CLIFF_X, options.reset_location);
        let reset = rewards::with_control(location * posture, action);
        (forward, reset)
    }

    fn irreversible(&self) -> bool {
        self.body.in_pit()
    }

    fn scene(&self) -> Scene {
        self.body.scene(2.0, [-2.3, 1.9])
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
