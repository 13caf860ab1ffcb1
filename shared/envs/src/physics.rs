//! What the five rapier tasks share: a world with the integration settings of
//! `docs/design/rapier.md`, a clone snapshot for hard resets, break detection (rapier's
//! quarantine), MuJoCo-style mass properties, collision groups and the scene shapes the renderer
//! draws.

use super::scene::{Geometry, Role, Shape};
use rapier2d::prelude::*;

/// How one env step is integrated: `substeps` rapier steps of `dt` each, every step with
/// `solver_iterations` substeps of its own, and the contact stiffness.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// The rapier time step (s).
    pub dt: f32,
    /// Rapier steps per env step (a zero-order hold of the action over them).
    pub substeps: usize,
    /// `IntegrationParameters::num_solver_iterations`: solver substeps per rapier step.
    pub solver_iterations: usize,
    /// Natural frequency (Hz) of contacts with fixed bodies; dynamic contacts get half.
    pub static_contact_hz: f32,
    /// Gravity along y (m/s²): -9.81 side on, 0 seen from above or in space.
    pub gravity_y: f32,
    /// `normalized_prediction_distance`, when the default (0.02) must change.
    pub prediction_distance: Option<f32>,
    /// Rapier's continuous collision detection (`max_ccd_substeps` 1, its default); `false` turns
    /// it off (`max_ccd_substeps` 0) where nothing is fast or thin enough to tunnel.
    pub ccd: bool,
    /// Rapier's contact recycling (`IntegrationParameters::contact_recycling`, its default):
    /// a pair whose relative pose drifted less than 5 cm since its last full update keeps its
    /// old contact points. It pays in scenes at rest; where bodies never stop it mostly costs
    /// its bookkeeping and leaves contacts up to that drift stale. `false` computes every
    /// pair's contacts on every step.
    pub contact_recycling: bool,
}

impl Settings {
    /// The simulated time of one env step (s).
    pub fn control_dt(&self) -> f32 {
        self.dt * self.substeps as f32
    }
}

/// A copy of every set of a world: restoring it replays bit for bit (the tests check it).
#[derive(Clone)]
pub struct Snapshot {
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
}

/// A rapier world stepped `Settings::substeps` times per env step.
pub struct Sim {
    /// The rapier world; the tasks build their bodies into it.
    pub world: PhysicsWorld,
    /// The integration settings.
    pub settings: Settings,
    /// Env steps since the pipeline's workspace was last renewed ([`RENEW_PIPELINE_EVERY`]).
    steps_on_pipeline: usize,
}

/// How many env steps a physics pipeline serves before a fresh one replaces it. Rapier's
/// workspace buffers only grow: it zeroes its multibody Jacobian buffer, sized for the most
/// contacts ever seen, on every step, so a world that once lay in a heap of contacts would pay
/// for them ever after. The pipeline holds no state of the simulation (a fresh one every step
/// replays bit for bit), so renewing it costs only its first allocations.
pub const RENEW_PIPELINE_EVERY: usize = 100;

impl Sim {
    /// An empty world with `settings`, without the broad phase's tree optimization (its cost
    /// buys nothing with a dozen colliders).
    pub fn new(settings: Settings) -> Self {
        let mut world = PhysicsWorld::new();
        world.physics_pipeline = fresh_pipeline();
        world.gravity = Vector::new(0.0, settings.gravity_y);
        world.broad_phase = BroadPhaseBvh::with_optimization_strategy(BvhOptimizationStrategy::None);
        let p = &mut world.integration_parameters;
        p.dt = settings.dt;
        p.num_solver_iterations = settings.solver_iterations;
        p.static_contact_softness.natural_frequency = settings.static_contact_hz;
        p.contact_softness.natural_frequency = settings.static_contact_hz / 2.0;
        if let Some(d) = settings.prediction_distance {
            p.normalized_prediction_distance = d;
        }
        if !settings.ccd {
            p.max_ccd_substeps = 0;
        }
        p.contact_recycling = settings.contact_recycling;
        Sim {
            world,
            settings,
            steps_on_pipeline: 0,
        }
    }

    /// Copies the world's state.
    pub fn snapshot(&self) -> Snapshot {
        let w = &self.world;
        Snapshot {
            islands: w.islands.clone(),
            broad_phase: w.broad_phase.clone(),
            narrow_phase: w.narrow_phase.clone(),
            bodies: w.bodies.clone(),
            colliders: w.colliders.clone(),
            impulse_joints: w.impulse_joints.clone(),
            multibody_joints: w.multibody_joints.clone(),
        }
    }

    /// Puts the world back in the state of `snap` (cheap: nothing is rebuilt), with a fresh pipeline
    /// as after a build.
    pub fn restore(&mut self, snap: &Snapshot) {
        let w = &mut self.world;
        w.islands.clone_from(&snap.islands);
        w.broad_phase.clone_from(&snap.broad_phase);
        w.narrow_phase.clone_from(&snap.narrow_phase);
        w.bodies.clone_from(&snap.bodies);
        w.colliders.clone_from(&snap.colliders);
        w.impulse_joints.clone_from(&snap.impulse_joints);
        w.multibody_joints.clone_from(&snap.multibody_joints);
        w.ccd_solver = CCDSolver::new();
        self.renew_pipeline();
    }

    /// Replaces the pipeline with a fresh one: its workspace only, no state of the simulation.
    pub(crate) fn renew_pipeline(&mut self) {
        self.world.physics_pipeline = fresh_pipeline();
        self.steps_on_pipeline = 0;
    }

    /// Counts an env step on the pipeline, renewing it every [`RENEW_PIPELINE_EVERY`] steps.
    fn begin_env_step(&mut self) {
        if self.steps_on_pipeline >= RENEW_PIPELINE_EVERY {
            self.renew_pipeline();
        }
        self.steps_on_pipeline += 1;
    }

    /// Runs the rapier steps of one env step. `false` when a body went non-finite and rapier
    /// quarantined it: the world is broken until the next hard reset.
    pub fn advance(&mut self) -> bool {
        self.begin_env_step();
        for _ in 0..self.settings.substeps {
            self.world.step();
            if !self.world.quarantine().is_empty() {
                return false;
            }
        }
        true
    }

    /// Runs one rapier step with a per-step callback first (forces that depend on the state,
    /// such as the cup's spring). `false` as for [`Sim::advance`].
    pub fn advance_with(&mut self, mut before_step: impl FnMut(&mut PhysicsWorld)) -> bool {
        self.begin_env_step();
        for _ in 0..self.settings.substeps {
            before_step(&mut self.world);
            self.world.step();
            if !self.world.quarantine().is_empty() {
                return false;
            }
        }
        true
    }

    /// The shapes of every enabled collider, in world coordinates, with the role each was
    /// tagged with (its `user_data`, see [`tag`]).
    pub fn shapes(&self) -> Vec<Shape> {
        let mut out = Vec::with_capacity(self.world.colliders.len());
        for (_, c) in self.world.colliders.iter() {
            if !c.is_enabled() {
                continue;
            }
            // From the body's pose: a collider's own pose is synced only at the next step.
            let pose = match (c.parent(), c.position_wrt_parent()) {
                (Some(h), Some(rel)) => *self.world.bodies[h].position() * *rel,
                _ => *c.position(),
            };
            let role = Role::from_tag(c.user_data);
            let p = |v: Vector| {
                let w = pose.transform_point(v);
                [w.x, w.y]
            };
            let shape = c.shape();
            let geometry = if let Some(cap) = shape.as_capsule() {
                Geometry::Capsule {
                    a: p(cap.segment.a),
                    b: p(cap.segment.b),
                    radius: cap.radius,
                }
            } else if let Some(b) = shape.as_cuboid() {
                let h = b.half_extents;
                let corners = [
                    Vector::new(-h.x, -h.y),
                    Vector::new(h.x, -h.y),
                    Vector::new(h.x, h.y),
                    Vector::new(-h.x, h.y),
                ];
                Geometry::Polygon(corners.iter().map(|v| p(*v)).collect())
            } else if let Some(ball) = shape.as_ball() {
                Geometry::Circle {
                    center: p(Vector::ZERO),
                    radius: ball.radius,
                }
            } else if let Some(s) = shape.as_segment() {
                Geometry::Segment { a: p(s.a), b: p(s.b) }
            } else {
                continue;
            };
            out.push(Shape { geometry, role });
        }
        out
    }
}

/// A physics pipeline without rapier's statistics counters (nothing reads them).
fn fresh_pipeline() -> PhysicsPipeline {
    let mut pipeline = PhysicsPipeline::new();
    pipeline.counters.disable();
    pipeline
}

/// The collision group of terrain and fixed obstacles.
pub const TERRAIN: Group = Group::GROUP_1;
/// The collision group of a robot's links.
pub const ROBOT: Group = Group::GROUP_2;
/// The collision group of free objects (a puck, a ball).
pub const OBJECT: Group = Group::GROUP_3;

/// Interaction groups: member of `member`, colliding with anything in `filter`.
pub fn groups(member: Group, filter: Group) -> InteractionGroups {
    InteractionGroups::new(member, filter, InteractionTestMode::And)
}

/// The `user_data` that tags a collider with its role in a picture.
pub fn tag(role: Role) -> u128 {
    role as u128
}

/// Mass properties of a MuJoCo capsule from `a` to `b` (body frame) of radius `r`, density
/// `rho` (kg/m³, MuJoCo's default is 1000) taken in 3-D as MuJoCo does: the mass of the solid
/// capsule and its moment of inertia about the axis normal to the plane through its centre.
pub fn capsule_mass(a: [f32; 2], b: [f32; 2], r: f32, rho: f32) -> MassProperties {
    let (a, b, r, rho) = (
        [f64::from(a[0]), f64::from(a[1])],
        [f64::from(b[0]), f64::from(b[1])],
        f64::from(r),
        f64::from(rho),
    );
    let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
    let pi = std::f64::consts::PI;
    let m_cyl = rho * pi * r * r * len;
    let m_hemi = rho * 2.0 / 3.0 * pi * r.powi(3);
    let i_cyl = m_cyl * (3.0 * r * r + len * len) / 12.0;
    // Each hemisphere about its own centre of mass, then moved out to it (3r/8 past the end).
    let d = len / 2.0 + 3.0 * r / 8.0;
    let i_hemi = m_hemi * (83.0 / 320.0 * r * r + d * d);
    let mass = m_cyl + 2.0 * m_hemi;
    let centre = Vector::new(((a[0] + b[0]) / 2.0) as f32, ((a[1] + b[1]) / 2.0) as f32);
    MassProperties::new(centre, mass as f32, (i_cyl + 2.0 * i_hemi) as f32)
}

/// A MuJoCo capsule given by its centre `pos`, half length `half` and the direction it points
/// along (a unit vector in the plane).
pub fn capsule_ends(pos: [f32; 2], dir: [f32; 2], half: f32) -> ([f32; 2], [f32; 2]) {
    (
        [pos[0] - dir[0] * half, pos[1] - dir[1] * half],
        [pos[0] + dir[0] * half, pos[1] + dir[1] * half],
    )
}

/// A vector from an array.
pub fn v(p: [f32; 2]) -> Vector {
    Vector::new(p[0], p[1])
}

/// A massless capsule collider (mass comes from [`capsule_mass`]) with a role tag.
pub fn capsule_collider(a: [f32; 2], b: [f32; 2], r: f32, role: Role) -> ColliderBuilder {
    ColliderBuilder::capsule_from_endpoints(v(a), v(b), r)
        .density(0.0)
        .user_data(tag(role))
}

/// A fixed box of terrain from `lo` to `hi` (corners), tagged as terrain.
pub fn terrain_box(world: &mut PhysicsWorld, lo: [f32; 2], hi: [f32; 2], friction: f32, role: Role) {
    let body = world.insert_body(
        RigidBodyBuilder::fixed().translation(Vector::new((lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0)),
    );
    let c = ColliderBuilder::cuboid((hi[0] - lo[0]) / 2.0, (hi[1] - lo[1]) / 2.0)
        .friction(friction)
        .friction_combine_rule(CoefficientCombineRule::Max)
        .collision_groups(groups(TERRAIN, ROBOT | OBJECT))
        .user_data(tag(role));
    world.insert_collider(c, Some(body));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn capsule_mass_matches_mujoco_density() {
        // gym Walker2d's thigh: fromto 0.45 m, r 0.05, density 1000 gives 4.06 kg.
        let m = capsule_mass([0.0, 0.0], [0.0, 0.45], 0.05, 1000.0);
        assert!((m.mass() - 4.058).abs() < 0.01, "{}", m.mass());
        assert!((m.local_com.y - 0.225).abs() < 1e-6);
        // A slender rod's inertia tends to mL²/12 about its centre.
        let rod = capsule_mass([0.0, 0.0], [1.0, 0.0], 0.001, 1000.0);
        let ml2 = rod.mass() / 12.0;
        let i = 1.0 / rod.inv_principal_inertia;
        assert!((i - ml2).abs() / ml2 < 0.01, "{i} vs {ml2}");
    }

    #[test]
    fn snapshot_restore_replays_bit_for_bit() {
        let mut sim = Sim::new(Settings {
            dt: 0.01,
            substeps: 5,
            solver_iterations: 1,
            static_contact_hz: 480.0,
            gravity_y: -9.81,
            prediction_distance: None,
            ccd: true,
            contact_recycling: true,
        });
        terrain_box(&mut sim.world, [-2.0, -1.0], [2.0, 0.0], 0.5, Role::Terrain);
        let ball = sim.world.insert_body(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(0.0, 0.5))
                .can_sleep(false),
        );
        sim.world.insert_collider(
            ColliderBuilder::ball(0.1).collision_groups(groups(OBJECT, TERRAIN)),
            Some(ball),
        );
        let snap = sim.snapshot();
        let run = |sim: &mut Sim| {
            for _ in 0..40 {
                assert!(sim.advance());
            }
            sim.world.bodies[ball].translation()
        };
        let first = run(&mut sim);
        assert!(
            first.y < 0.2 && first.y > 0.05,
            "the ball rests on the ground: {first:?}"
        );
        sim.restore(&snap);
        assert_eq!(sim.world.bodies[ball].translation(), Vector::new(0.0, 0.5));
        assert_eq!(run(&mut sim), first);
        assert_eq!(sim.shapes().len(), 2);
    }
}
