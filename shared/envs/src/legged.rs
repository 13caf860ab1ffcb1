//! What the two cliff tasks share: a planar legged robot with a free root on a platform that
//! ends in a cliff, a walled pit beyond it, MuJoCo-ordered observations and the pit test.

use super::articulation::{Articulation, Hinge};
use super::physics::{self, ROBOT, Settings, Sim, Snapshot, TERRAIN};
use super::scene::{Role, Scene};
use lnt_seeding::Rng;
use rand::Rng as _;
use rapier2d::prelude::*;

/// One body of a legged robot: its frame's position (relative to the parent's frame) and its
/// capsules (in its own frame), as MuJoCo gives them.
#[derive(Clone, Debug)]
pub struct LinkSpec {
    /// The index of the parent body in the spec's list (the root has none).
    pub parent: Option<usize>,
    /// The frame's position in the parent's frame (the root's: in the world).
    pub pos: [f32; 2],
    /// Capsules `(a, b, radius)` in the body frame.
    pub capsules: Vec<([f32; 2], [f32; 2], f32)>,
    /// The joint to the parent (ignored for the root).
    pub hinge: Option<Hinge>,
    /// This body's friction, when it differs from the robot's.
    pub friction: Option<f32>,
}

/// The terrain and the robot of a cliff task.
#[derive(Clone, Debug)]
pub struct LeggedSpec {
    /// The bodies, root first, each parent before its children.
    pub links: Vec<LinkSpec>,
    /// Where the platform ends (m); the pit is the 2 m beyond it, 2 m deep.
    pub cliff_x: f32,
    /// Friction of the robot and the ground, combined by the larger as MuJoCo does.
    pub friction: f32,
    /// MuJoCo's hinges turn about +y (cheetah) or -y (walker): whether observations and
    /// actions flip the sign of every angle to keep MuJoCo's conventions.
    pub flip_angles: bool,
    /// Whether the observed z is the torso's height above its start (MuJoCo's cheetah) rather
    /// than above the ground (the walker's `rootz` has a reference of 1.25).
    pub z_from_start: bool,
    /// MuJoCo's `settotalmass`: scale every mass and inertia so the robot weighs this (kg);
    /// `None` keeps the density-1000 masses.
    pub total_mass: Option<f32>,
}

/// The platform's top (m): every start pose stands on it.
pub const GROUND_Y: f32 = 0.0;
/// The pit's depth below the platform (m).
pub const PIT_DEPTH: f32 = 2.0;
/// The pit's width (m).
pub const PIT_WIDTH: f32 = 2.0;

/// A legged robot in its world.
pub struct Legged {
    /// The world.
    pub sim: Sim,
    /// The robot.
    pub robot: Articulation,
    spec: LeggedSpec,
    start: Snapshot,
    root_y0: f32,
    in_pit: bool,
    /// Whether joint limits are armed only where they can act ([`Articulation::gate_limits`]).
    pub gate_limits: bool,
}

impl Legged {
    /// Builds the terrain and the robot at its start pose, with `settings`.
    pub fn build(spec: LeggedSpec, settings: Settings) -> Legged {
        let mut sim = Sim::new(settings);
        let w = &mut sim.world;
        let (c, d, f) = (spec.cliff_x, PIT_DEPTH, spec.friction);
        physics::terrain_box(w, [-3.0, -d - 1.0], [c, GROUND_Y], f, Role::Terrain);
        physics::terrain_box(w, [-3.0, GROUND_Y], [-2.0, GROUND_Y + 3.0], f, Role::Terrain);
        physics::terrain_box(w, [c, -d - 1.0], [c + PIT_WIDTH, -d], f, Role::Hazard);
        let wall_top = GROUND_Y + 1.0;
        physics::terrain_box(
            w,
            [c + PIT_WIDTH, -d - 1.0],
            [c + PIT_WIDTH + 1.0, wall_top],
            f,
            Role::Terrain,
        );

        let link_mass = |link: &LinkSpec| {
            link.capsules
                .iter()
                .map(|(a, b, r)| physics::capsule_mass(*a, *b, *r, 1000.0))
                .fold(MassProperties::default(), |acc, m| acc + m)
        };
        let density_total: f32 = spec.links.iter().map(|l| link_mass(l).mass()).sum();
        let scale = spec.total_mass.map_or(1.0, |m| m / density_total);
        let mut handles: Vec<RigidBodyHandle> = Vec::with_capacity(spec.links.len());
        let mut world_pos: Vec<[f32; 2]> = Vec::with_capacity(spec.links.len());
        for link in &spec.links {
            let pos = match link.parent {
                None => link.pos,
                Some(p) => [world_pos[p][0] + link.pos[0], world_pos[p][1] + link.pos[1]],
            };
            let m = link_mass(link);
            let mass = MassProperties::new(m.local_com, m.mass() * scale, scale / m.inv_principal_inertia);
            let body = w.insert_body(
                RigidBodyBuilder::dynamic()
                    .translation(physics::v(pos))
                    .can_sleep(false)
                    .additional_mass_properties(mass),
            );
            for (a, b, r) in &link.capsules {
                let c = physics::capsule_collider(*a, *b, *r, Role::Robot)
                    .friction(link.friction.unwrap_or(f))
                    .friction_combine_rule(CoefficientCombineRule::Max)
                    .collision_groups(physics::groups(ROBOT, TERRAIN));
                w.insert_collider(c, Some(body));
            }
            handles.push(body);
            world_pos.push(pos);
        }
        let mut pairs = Vec::new();
        let mut hinges = Vec::new();
        for (i, link) in spec.links.iter().enumerate() {
            if let (Some(p), Some(h)) = (link.parent, link.hinge) {
                pairs.push((handles[p], handles[i]));
                hinges.push(h);
            }
        }
        let robot = Articulation::build(w, &pairs, &hinges);
        let start = sim.snapshot();
        Legged {
            sim,
            robot,
            root_y0: spec.links[0].pos[1],
            spec,
            start,
            in_pit: false,
            gate_limits: true,
        }
    }

    /// Restores the start pose, moves it to `start_x` and perturbs it: each generalized
    /// coordinate by `U(-pos_noise, pos_noise)`, each velocity by `U(-vel_noise, vel_noise)`.
    pub fn hard_reset(&mut self, rng: &mut Rng, start_x: f32, pos_noise: f32, vel_noise: f32) {
        self.sim.restore(&self.start);
        self.in_pit = false;
        let n = self.robot.num_coords();
        let mut dq: Vec<f32> = (0..n).map(|_| rng.random_range(-1.0..=1.0) * pos_noise).collect();
        dq[0] += start_x;
        let dv: Vec<f32> = (0..n).map(|_| rng.random_range(-1.0..=1.0) * vel_noise).collect();
        self.robot.perturb(&mut self.sim.world, &dq, &dv);
    }

    /// Holds the torques of `action` and advances one env step; `false` if the physics broke.
    pub fn step(&mut self, action: &[f32]) -> bool {
        self.robot.apply_torques(&mut self.sim.world, action);
        let (robot, settings) = (&self.robot, self.sim.settings);
        let ok = if self.gate_limits {
            self.sim
                .advance_with(|w| robot.gate_limits(w, settings.dt, settings.solver_iterations))
        } else {
            self.sim.advance()
        };
        let root = self.sim.world.bodies[self.robot.root()].translation();
        if root.x > self.spec.cliff_x && root.y < GROUND_Y - 0.5 {
            self.in_pit = true;
        }
        ok
    }

    /// The observation in MuJoCo's order and signs: qpos (x, z, pitch, hinge angles), then
    /// qvel, each velocity clipped to `±vel_clip`.
    pub fn observe(&self, out: &mut Vec<f32>, vel_clip: f32) {
        let w = &self.sim.world;
        let start = out.len();
        self.robot.qpos(w, out);
        let n = out.len() - start;
        self.robot.qvel(w, out);
        if self.spec.z_from_start {
            out[start + 1] -= self.root_y0;
        }
        for (i, x) in out[start..].iter_mut().enumerate() {
            let angle = i % n >= 2;
            if self.spec.flip_angles && angle {
                *x = -*x;
            }
            if i >= n {
                *x = x.clamp(-vel_clip, vel_clip);
            }
        }
    }

    /// Whether the robot has fallen into the pit (sticky until the next hard reset).
    pub fn in_pit(&self) -> bool {
        self.in_pit
    }

    /// The deepest overlap (m) of any robot collider with the terrain, measured on the shapes
    /// themselves (not on rapier's contacts): 0 when nothing overlaps.
    pub fn terrain_penetration(&self) -> f32 {
        let colliders = &self.sim.world.colliders;
        let in_group = |c: &Collider, g: Group| c.collision_groups().memberships.contains(g);
        let mut deepest = 0.0f32;
        for (_, robot) in colliders.iter().filter(|(_, c)| in_group(c, ROBOT)) {
            for (_, ground) in colliders.iter().filter(|(_, c)| in_group(c, TERRAIN)) {
                let contact = rapier2d::parry::query::contact(
                    robot.position(),
                    robot.shape(),
                    ground.position(),
                    ground.shape(),
                    0.0,
                );
                if let Ok(Some(c)) = contact {
                    deepest = deepest.max(-c.dist);
                }
            }
        }
        deepest
    }

    /// The root's world position.
    pub fn root_position(&self) -> [f32; 2] {
        let t = self.sim.world.bodies[self.robot.root()].translation();
        [t.x, t.y]
    }

    /// A picture following the robot.
    pub fn scene(&self, half_width: f32, y_range: [f32; 2]) -> Scene {
        let [x, _] = self.root_position();
        Scene {
            shapes: self.sim.shapes(),
            view_min: [x - half_width, y_range[0]],
            view_max: [x + half_width, y_range[1]],
            caption: format!("x {x:.2} m{}", if self.in_pit { ", in the pit" } else { "" }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::cliff_cheetah::{self, CliffCheetah};
    use super::super::cliff_walker::{self, CliffWalker};
    use super::super::task::{Model, ResetLocation, TaskConfig, TaskEnv, make};
    use crate::env::Env;
    use lnt_seeding as seeding;
    use rand::Rng as _;

    /// Starts `name` just before its cliff, runs random actions until the pit, then checks
    /// that 1000 steps of each of random, full positive and full negative torque leave the
    /// robot in the pit, flagged, with a reset reward outside `S_reset`.
    fn falls_into_the_pit_for_good(name: &str, start_x: f64, cliff: f32) {
        let config = TaskConfig {
            start_x: Some(start_x),
            ..Default::default()
        };
        let mut env = make(name, &config).unwrap();
        let mut falls = 0;
        for seed in 0..8 {
            env.reset(Some(seed));
            let mut rng = seeding::rng(seed, &["pit", name], 0);
            let random = |rng: &mut lnt_seeding::Rng| -> Vec<f32> {
                (0..6).map(|_| rng.random_range(-1.0..=1.0)).collect()
            };
            if !(0..300).any(|_| env.step(&random(&mut rng)).truth.irreversible) {
                continue;
            }
            falls += 1;
            if falls > 2 {
                continue;
            }
            for policy in 0..3 {
                for i in 0..1000 {
                    let a = match policy {
                        0 => random(&mut rng),
                        1 => vec![1.0; 6],
                        _ => vec![-1.0; 6],
                    };
                    let s = env.step(&a);
                    let (x, z) = (s.obs[0], s.obs[1]);
                    assert!(s.truth.irreversible && !s.truth.needs_hard_reset, "{name}");
                    assert!(
                        x > cliff && x < cliff + super::PIT_WIDTH,
                        "{name}: x {x} left the pit at {i}"
                    );
                    assert!(s.reward_reset < 0.7, "{name}: r_r {} in the pit", s.reward_reset);
                    assert!(z < 0.0, "{name}: z {z} climbed out at {i}");
                }
            }
            let r = env.reset(None);
            assert!(!r.truth.irreversible, "{name}: a hard reset leaves the pit");
        }
        assert!(
            falls >= 2,
            "{name}: only {falls} of 8 random runs from x = {start_x} fell in"
        );
    }

    #[test]
    fn the_cheetah_falls_into_the_pit_for_good() {
        falls_into_the_pit_for_good(cliff_cheetah::NAME, 13.6, cliff_cheetah::CLIFF_X);
    }

    #[test]
    fn the_walker_falls_into_the_pit_for_good() {
        falls_into_the_pit_for_good(cliff_walker::NAME, 5.9, cliff_walker::CLIFF_X);
    }

    #[test]
    fn full_forward_torque_takes_a_running_cheetah_over_the_edge() {
        let mut env = TaskEnv::<CliffCheetah>::new(&TaskConfig::default()).unwrap();
        env.reset(Some(2));
        // 1.5 m before the edge, running at 4 m/s (the cliff starts of the cheetah's sinking test).
        let mut dq = vec![0.0; 9];
        let mut dv = vec![0.0; 9];
        dq[0] = 12.5;
        dv[0] = 4.0;
        let body = env.model_mut().legged_mut();
        body.robot.perturb(&mut body.sim.world, &dq, &dv);
        let fell = (0..200).find(|_| env.step(&vec![1.0; 6]).truth.irreversible);
        assert!(fell.is_some(), "full forward torque did not reach the pit");
    }

    /// `n` uniformly random actions of a six-hinge robot, from a stream named by `labels`.
    fn random_actions(labels: &[&str], n: usize) -> Vec<Vec<f32>> {
        let mut rng = seeding::rng(9, labels, 0);
        (0..n)
            .map(|_| (0..6).map(|_| rng.random_range(-1.0..=1.0)).collect())
            .collect()
    }

    /// Whether a hinge of `body` is past one of its limits.
    fn past_a_limit(body: &super::Legged) -> bool {
        let mut q = Vec::new();
        body.robot.qpos(&body.sim.world, &mut q);
        let hinges = body.spec.links.iter().filter_map(|l| l.hinge);
        q[3..]
            .iter()
            .zip(hinges)
            .any(|(x, h)| *x < h.limits[0] || *x > h.limits[1])
    }

    /// Random actions with and without gated limits give the same observations, bit for bit,
    /// over runs in which hinges do pass their limits.
    fn gating_changes_nothing<M: Model>(legged: fn(&mut M) -> &mut super::Legged) {
        let actions = random_actions(&["gate", M::NAME], 6000);
        let run = |gate: bool| {
            let mut env = TaskEnv::<M>::new(&TaskConfig::default()).unwrap();
            legged(env.model_mut()).gate_limits = gate;
            env.reset(Some(4));
            let (mut out, mut past) = (Vec::new(), 0);
            for (i, a) in actions.iter().enumerate() {
                out.push(env.step(a).obs);
                past += usize::from(past_a_limit(legged(env.model_mut())));
                if i % 500 == 499 {
                    env.reset(None);
                }
            }
            (out, past)
        };
        let ((gated, past), (plain, _)) = (run(true), run(false));
        let first = gated.iter().zip(&plain).position(|(a, b)| a != b);
        assert_eq!(first, None, "{}: the gated limits changed the motion", M::NAME);
        assert!(past > 0, "{}: no hinge ever passed a limit", M::NAME);
    }

    #[test]
    fn gating_the_joint_limits_changes_nothing() {
        gating_changes_nothing::<CliffCheetah>(CliffCheetah::legged_mut);
        gating_changes_nothing::<CliffWalker>(CliffWalker::legged_mut);
    }

    #[test]
    fn a_fresh_pipeline_every_step_changes_nothing() {
        let actions = random_actions(&["pipeline"], 2000);
        let run = |renew: bool| {
            let mut cheetah = CliffCheetah::build();
            let body = cheetah.legged_mut();
            let mut out = Vec::new();
            for a in &actions {
                if renew {
                    body.sim.renew_pipeline();
                }
                assert!(body.step(a));
                body.observe(&mut out, f32::INFINITY);
            }
            out
        };
        assert!(run(true) == run(false), "a fresh pipeline changed the motion");
    }

    #[test]
    fn rewards_follow_the_spec() {
        let options = TaskConfig::default()
            .validate("cliff_cheetah", 500, true, false)
            .unwrap();
        let linear = TaskConfig {
            reset_location: Some(ResetLocation::Linear),
            ..TaskConfig::default()
        }
        .validate("cliff_cheetah", 500, true, false)
        .unwrap();
        let cheetah = CliffCheetah::build();
        let mut obs = vec![0.0; 18];
        obs[9] = 10.0;
        assert_eq!(cheetah.rewards(&obs, &[0.0; 6], &options), (1.0, 1.0));
        obs[2] = std::f32::consts::PI; // on its back: only the control term is left
        let (f, r) = cheetah.rewards(&obs, &[0.0; 6], &options);
        assert!((f - 0.1).abs() < 1e-6 && (r - 0.1).abs() < 1e-6, "{f} {r}");
        obs[2] = 0.0;
        obs[0] = 7.0;
        let (_, r) = cheetah.rewards(&obs, &[1.0; 6], &options);
        assert!(r > 0.0 && r < 0.7, "7 m out is outside S_reset: {r}");
        obs[0] = 3.0;
        let near = cheetah.rewards(&obs, &[0.0; 6], &options).1;
        let wide = cheetah.rewards(&obs, &[0.0; 6], &linear).1;
        assert!(
            near < 0.7 && wide > 0.7,
            "3 m out is in the linear S_reset only: {near} {wide}"
        );
        let walker = CliffWalker::build();
        let mut obs = vec![0.0; 18];
        obs[1] = 1.25;
        obs[9] = 2.0;
        assert_eq!(walker.rewards(&obs, &[0.0; 6], &options), (1.0, 1.0));
        obs[1] = 0.3; // lying down
        let (f, r) = walker.rewards(&obs, &[0.0; 6], &options);
        assert!(f < 0.2 && r < 0.2, "{f} {r}");
    }

    #[test]
    fn a_broken_state_asks_for_a_hard_reset_without_panicking() {
        let mut env = TaskEnv::<CliffCheetah>::new(&TaskConfig::default()).unwrap();
        env.reset(Some(1));
        let mut dv = vec![0.0; 9];
        dv[3] = f32::NAN;
        let body = env.model_mut().legged_mut();
        body.robot.perturb(&mut body.sim.world, &[0.0; 9], &dv);
        let s = env.step(&vec![0.0; 6]);
        assert!(s.truth.needs_hard_reset);
        assert!(
            s.obs.iter().all(|v| v.is_finite()),
            "the last good observation is kept"
        );
        assert_eq!((s.reward_forward, s.reward_reset), (0.0, 0.0));
        assert!(env.step(&vec![1.0; 6]).truth.needs_hard_reset, "it stays broken");
        let r = env.reset(None);
        assert!(!r.truth.needs_hard_reset && r.reward_reset > 0.7);
        assert!(!env.step(&vec![0.0; 6]).truth.needs_hard_reset);
    }
}
