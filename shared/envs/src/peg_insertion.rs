//! Peg insertion (after LNT's `peg_insertion.xml`, made planar; side view, no gravity): a 3-link
//! arm on a fixed base whose last link carries a peg, and a block with a slot 0.066 m wide and
//! 0.1 m deep (5 mm of clearance a side). As in the paper's §6.6 the forward task removes the peg
//! and the reset task inserts it; every episode starts with the peg in the hole. Fully
//! reversible. Rewards and start distribution: [`super::spec`].

use super::articulation::{self, ArmLink, Articulation, Hinge};
use super::physics::{self, ROBOT, Settings, Sim, Snapshot, TERRAIN};
use super::rewards;
use super::scene::{Role, Scene};
use super::task::{Model, Options};
use lnt_seeding::Rng;
use rand::Rng as _;
use rapier2d::prelude::*;

/// The registry name.
pub const NAME: &str = "peg_insertion";
/// The slot's centre line (x, m).
pub const SLOT_X: f32 = 0.5;
/// The slot's floor (y, m).
pub const SLOT_FLOOR: f32 = -0.55;
/// The slot's depth (m): the rim is this far above the floor.
pub const SLOT_DEPTH: f32 = 0.1;
/// The slot's width (m).
pub const SLOT_WIDTH: f32 = 0.066;
/// The peg's length and width (m).
pub const PEG: [f32; 2] = [0.3, 0.056];
/// From the wrist hinge to the peg's top (m).
pub const WRIST: f32 = 0.02;
/// Torque per unit of action (N·m).
pub const GEAR: f32 = 2.0;
/// The two upper links' lengths (m).
const UPPER: [f32; 2] = [0.4, 0.32];

/// 5 × 0.01 s rapier steps per env step, two solver iterations, and a short prediction distance
/// so the contacts of a peg in a tight slot do not hold it (`docs/design/rapier.md`).
pub const SETTINGS: Settings = Settings {
    dt: 0.01,
    substeps: 5,
    solver_iterations: 2,
    static_contact_hz: 480.0,
    gravity_y: 0.0,
    prediction_distance: Some(0.005),
    ccd: true,
    contact_recycling: true,
};

/// The peg's bottom centre when fully inserted: the target of the reset task.
pub const GOAL_BOTTOM: [f32; 2] = [SLOT_X, SLOT_FLOOR + 0.001];

const fn hinge(damping: f32) -> Hinge {
    Hinge {
        anchor_parent: [0.0, 0.0],
        anchor_child: [0.0, 0.0],
        limits: [-2.6, 2.6],
        damping,
        armature: 0.04,
        stiffness: 0.0,
        gear: GEAR,
    }
}

const LINKS: [ArmLink; 3] = [
    ArmLink {
        length: UPPER[0],
        radius: 0.04,
        mass: 1.0,
        hinge: hinge(10.0),
    },
    ArmLink {
        length: UPPER[1],
        radius: 0.04,
        mass: 0.6,
        hinge: hinge(1.0),
    },
    ArmLink {
        length: WRIST + PEG[0],
        radius: 0.0,
        mass: 0.3,
        hinge: hinge(1.0),
    },
];

/// The joint angles that put the peg straight down with its bottom at `bottom` (elbow up):
/// two-link inverse kinematics for the wrist, then the wrist angle.
pub fn pose_with_bottom_at(bottom: [f32; 2]) -> [f32; 3] {
    let wrist = [bottom[0], bottom[1] + PEG[0] + WRIST];
    let (l1, l2) = (UPPER[0], UPPER[1]);
    let r2 = wrist[0] * wrist[0] + wrist[1] * wrist[1];
    let q2 = -((r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2))
        .clamp(-1.0, 1.0)
        .acos();
    let q1 = wrist[1].atan2(wrist[0]) - (l2 * q2.sin()).atan2(l1 + l2 * q2.cos());
    let q3 = -std::f32::consts::FRAC_PI_2 - q1 - q2;
    [q1, q2, q3]
}

/// The joint angles that put the peg straight down with its bottom at [`GOAL_BOTTOM`].
pub fn inserted_pose() -> [f32; 3] {
    pose_with_bottom_at(GOAL_BOTTOM)
}

/// The away start ([`crate::task::Start::Away`]): the peg straight down, its bottom this far
/// above the rim (m) …
pub const AWAY_HEIGHT: [f32; 2] = [0.05, 0.15];
/// … and this far to either side of the slot's centre line (m): always out of the hole, 0.15 to
/// 0.27 m from the goal.
pub const AWAY_SIDE: f32 = 0.1;

/// The peg insertion task.
pub struct PegInsertion {
    sim: Sim,
    arm: Articulation,
    start: Snapshot,
}

impl PegInsertion {
    /// The peg's bottom and top centres, `[bx, by, tx, ty]`.
    pub fn peg_ends(&self) -> [f32; 4] {
        let pose = self.sim.world.bodies[self.arm.link(2)].position();
        let b = pose.transform_point(Vector::new(WRIST + PEG[0], 0.0));
        let t = pose.transform_point(Vector::new(WRIST, 0.0));
        [b.x, b.y, t.x, t.y]
    }

    /// In the hole: the peg's bottom within 0.1 m of the goal and below the rim, from an
    /// observation.
    pub fn in_hole(obs: &[f32]) -> bool {
        let (bx, by) = (obs[6], obs[7]);
        let d = ((bx - GOAL_BOTTOM[0]).powi(2) + (by - GOAL_BOTTOM[1]).powi(2)).sqrt();
        d < 0.1 && by < SLOT_FLOOR + SLOT_DEPTH
    }

    /// How far the peg's bottom is from the goal (m), from an observation.
    pub fn distance_from_hole(obs: &[f32]) -> f32 {
        ((obs[6] - GOAL_BOTTOM[0]).powi(2) + (obs[7] - GOAL_BOTTOM[1]).powi(2)).sqrt()
    }

    /// Moves the arm's joints by `dq` at rest (tests use it to start outside the hole).
    pub fn move_joints(&mut self, dq: [f32; 3]) {
        self.arm.perturb(&mut self.sim.world, &dq, &[0.0; 3]);
    }
}

impl Model for PegInsertion {
    const NAME: &'static str = NAME;
    const EPISODE_STEPS: usize = 50;
    const OBS_DIM: usize = 10;
    const ACT_DIM: usize = 3;
    const AWAY_START: bool = true;

    fn build() -> Self {
        let mut sim = Sim::new(SETTINGS);
        let w = &mut sim.world;
        let arm = articulation::planar_arm(w, [0.0, 0.0], &LINKS, TERRAIN);
        let peg = ColliderBuilder::cuboid(PEG[0] / 2.0, PEG[1] / 2.0)
            .translation(Vector::new(WRIST + PEG[0] / 2.0, 0.0))
            .density(0.0)
            .friction(0.3)
            .collision_groups(physics::groups(ROBOT, TERRAIN))
            .user_data(physics::tag(Role::Object));
        w.insert_collider(peg, Some(arm.link(2)));
        // The block: a floor under the slot and a shoulder on each side of it.
        let rim = SLOT_FLOOR + SLOT_DEPTH;
        let (l, r) = (SLOT_X - SLOT_WIDTH / 2.0, SLOT_X + SLOT_WIDTH / 2.0);
        physics::terrain_box(
            w,
            [l - 0.3, SLOT_FLOOR - 0.1],
            [r + 0.3, SLOT_FLOOR],
            0.3,
            Role::Terrain,
        );
        physics::terrain_box(w, [l - 0.3, SLOT_FLOOR], [l, rim], 0.3, Role::Terrain);
        physics::terrain_box(w, [r, SLOT_FLOOR], [r + 0.3, rim], 0.3, Role::Terrain);
        let q = inserted_pose();
        arm.perturb(w, &q, &[0.0; 3]);
        let start = sim.snapshot();
        PegInsertion { sim, arm, start }
    }

    fn hard_reset(&mut self, rng: &mut Rng, options: &Options) {
        let noise = options.init_noise_scale;
        self.sim.restore(&self.start);
        let mut dq = [0.0; 3];
        if options.away {
            let bottom = [
                SLOT_X + rng.random_range(-AWAY_SIDE..=AWAY_SIDE),
                SLOT_FLOOR + SLOT_DEPTH + rng.random_range(AWAY_HEIGHT[0]..=AWAY_HEIGHT[1]),
            ];
            let (to, from) = (pose_with_bottom_at(bottom), inserted_pose());
            dq = [to[0] - from[0], to[1] - from[1], to[2] - from[2]];
        }
        let mut u = |s: f32| rng.random_range(-1.0..=1.0) * s * noise;
        let dq = [dq[0] + u(0.004), dq[1] + u(0.004), dq[2] + u(0.004)];
        let dv = [u(0.01), u(0.01), u(0.01)];
        self.arm.perturb(&mut self.sim.world, &dq, &dv);
    }

    fn step(&mut self, action: &[f32]) -> bool {
        self.arm.apply_torques(&mut self.sim.world, action);
        self.sim.advance()
    }

    fn observe(&self, out: &mut Vec<f32>) {
        self.arm.qpos(&self.sim.world, out);
        self.arm.qvel(&self.sim.world, out);
        out.extend_from_slice(&self.peg_ends());
    }

    fn rewards(&self, obs: &[f32], action: &[f32], _: &Options) -> (f32, f32) {
        let out = (PegInsertion::distance_from_hole(obs) / 0.3).clamp(0.0, 1.0);
        let inside = if PegInsertion::in_hole(obs) { 1.0 } else { 0.0 };
        (
            rewards::with_control(out, action),
            rewards::with_control(inside, action),
        )
    }

    fn irreversible(&self) -> bool {
        false
    }

    fn scene(&self) -> Scene {
        Scene {
            shapes: self.sim.shapes(),
            view_min: [-0.3, -0.75],
            view_max: [0.9, 0.45],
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
    fn the_start_has_the_peg_in_the_hole() {
        let q = inserted_pose();
        let env = TaskEnv::<PegInsertion>::new(&TaskConfig::default()).unwrap();
        let ends = env.model().peg_ends();
        assert!(
            (ends[0] - GOAL_BOTTOM[0]).abs() < 0.01 && (ends[1] - GOAL_BOTTOM[1]).abs() < 0.01,
            "{ends:?} {q:?}"
        );
        assert!((ends[2] - ends[0]).abs() < 0.01, "the peg points down");
    }

    #[test]
    fn the_peg_can_be_pulled_out_and_the_rewards_swap() {
        let mut env = TaskEnv::<PegInsertion>::new(&TaskConfig::default()).unwrap();
        let r = env.reset(Some(3));
        assert!(r.reward_reset > 0.9 && PegInsertion::in_hole(&r.obs));
        let mut best = 0.0f32;
        let mut out = None;
        for _ in 0..50 {
            let s = env.step(&vec![1.0, -1.0, -1.0]);
            best = best.max(s.reward_forward);
            if !PegInsertion::in_hole(&s.obs) && out.is_none() {
                out = Some(s.clone());
            }
        }
        let out = out.expect("full torque never pulled the peg out");
        assert!(out.reward_reset < 0.7, "out of the hole is out of S_reset");
        assert!(best > 0.6, "forward reward after removal: {best}");
        // Reversible: going back towards the hole can re-insert it (nothing is lost).
        assert!(!out.truth.irreversible);
    }

    #[test]
    fn the_away_start_is_outside_the_hole_and_the_peg_points_down() {
        let config = TaskConfig {
            start: Some(crate::task::Start::Away),
            ..TaskConfig::default()
        };
        let mut env = TaskEnv::<PegInsertion>::new(&config).unwrap();
        let mut xs = Vec::new();
        for seed in 0..20 {
            let r = env.reset(Some(seed));
            let d = PegInsertion::distance_from_hole(&r.obs);
            assert!(
                !PegInsertion::in_hole(&r.obs) && r.reward_reset < 0.7,
                "seed {seed}: {:?}",
                r.obs
            );
            assert!((0.14..0.29).contains(&d), "seed {seed}: {d} m from the goal");
            assert!(
                (r.obs[8] - r.obs[6]).abs() < 0.02,
                "the peg points down: {:?}",
                r.obs
            );
            assert!(
                r.obs[7] > SLOT_FLOOR + SLOT_DEPTH + 0.04,
                "above the rim: {:?}",
                r.obs
            );
            xs.push(r.obs[6]);
        }
        assert!(xs.iter().any(|&x| x < SLOT_X - 0.03) && xs.iter().any(|&x| x > SLOT_X + 0.03));
        // It steps like any start: the peg can be pushed back down into the hole's reach.
        let s = env.step(&vec![0.0, 0.0, 0.0]);
        assert!(s.obs.iter().all(|v| v.is_finite()));
        let refused = crate::task::make(crate::pusher::NAME, &config).err().unwrap();
        assert!(refused.to_string().contains("start"), "{refused}");
    }

    #[test]
    fn the_peg_never_leaves_through_the_block() {
        let mut env = TaskEnv::<PegInsertion>::new(&TaskConfig::default()).unwrap();
        env.reset(Some(1));
        let mut rng = lnt_seeding::rng(1, &["peg"], 0);
        for i in 0..5000 {
            let a: Vec<f32> = (0..3).map(|_| rng.random_range(-1.0..=1.0)).collect();
            let s = env.step(&a);
            for y in [s.obs[7], s.obs[9]] {
                assert!(
                    y > SLOT_FLOOR - 0.02,
                    "the peg went through the floor at {i}: {:?}",
                    s.obs
                );
            }
            if i % 50 == 49 {
                env.reset(None);
            }
        }
    }
}
