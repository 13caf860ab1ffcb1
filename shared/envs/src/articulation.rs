//! A robot as one rapier multibody (reduced coordinates): hinge joints with MuJoCo's damping,
//! armature and stiffness, torque motors, and reading and perturbing its generalized state.

use rapier2d::prelude::*;

/// How far (rad) beyond what its speed covers in one rapier step a joint must be from a limit
/// for [`Articulation::gate_limits`] to disarm it when a step has several substeps: room for the
/// acceleration of a step.
pub const LIMIT_MARGIN: f32 = 0.15;

/// A hinge of an [`Articulation`], as MuJoCo describes one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hinge {
    /// The joint's position in the parent body's frame.
    pub anchor_parent: [f32; 2],
    /// The joint's position in the child body's frame.
    pub anchor_child: [f32; 2],
    /// Angle limits (rad, counter-clockwise).
    pub limits: [f32; 2],
    /// Viscous damping (N·m·s/rad).
    pub damping: f32,
    /// Rotor inertia added to the joint's diagonal (kg·m²).
    pub armature: f32,
    /// A spring towards angle 0 (N·m/rad); 0 for none.
    pub stiffness: f32,
    /// Torque per unit of action (N·m): the motor's gear.
    pub gear: f32,
}

/// A multibody: a root (free if dynamic, welded if fixed) and hinged links.
#[derive(Clone, Debug)]
pub struct Articulation {
    mb: MultibodyIndex,
    root: RigidBodyHandle,
    /// Each hinge's (parent, child) bodies.
    pairs: Vec<(RigidBodyHandle, RigidBodyHandle)>,
    /// Each hinge's link id in the multibody.
    link_ids: Vec<usize>,
    /// Each hinge's index in the generalized coordinates.
    dofs: Vec<usize>,
    gears: Vec<f32>,
    limits: Vec<[f32; 2]>,
    free_root: bool,
}

impl Articulation {
    /// Builds the multibody: `hinges[i]` joins `bodies[i].0` (parent) to `bodies[i].1`
    /// (child); the first parent is the root. Sets every DoF's damping and armature as given,
    /// the free root's to 0 (rapier defaults angular DoFs to 0.1), and disables self contacts.
    pub fn build(
        world: &mut PhysicsWorld,
        bodies: &[(RigidBodyHandle, RigidBodyHandle)],
        hinges: &[Hinge],
    ) -> Articulation {
        assert_eq!(bodies.len(), hinges.len(), "one hinge per (parent, child) pair");
        for (&(parent, child), h) in bodies.iter().zip(hinges) {
            let joint = RevoluteJointBuilder::new()
                .local_anchor1(Vector::new(h.anchor_parent[0], h.anchor_parent[1]))
                .local_anchor2(Vector::new(h.anchor_child[0], h.anchor_child[1]))
                .limits(h.limits)
                .contacts_enabled(false);
            world
                .insert_multibody_joint(parent, child, joint)
                .expect("a tree of hinges is a valid multibody");
        }
        let root = bodies[0].0;
        let free_root = world.bodies[root].is_dynamic();
        let mb = world
            .multibody_joints
            .rigid_body_link(root)
            .expect("the root is in the multibody")
            .multibody;
        // The DoF ids settle on the first forward kinematics: until then a multibody rooted on a
        // fixed body carries three extra root DoFs.
        world
            .multibody_joints
            .get_multibody_mut(mb)
            .unwrap()
            .forward_kinematics(&world.bodies, true);
        let link_ids: Vec<usize> = bodies
            .iter()
            .map(|(_, c)| world.multibody_joints.rigid_body_link(*c).unwrap().id)
            .collect();
        let multibody = world.multibody_joints.get_multibody_mut(mb).unwrap();
        multibody.set_self_contacts_enabled(false);
        let dofs: Vec<usize> = link_ids
            .iter()
            .map(|id| multibody.link(*id).unwrap().assembly_id())
            .collect();
        if free_root {
            for i in 0..3 {
                multibody.damping_mut()[i] = 0.0;
                multibody.armature_mut()[i] = 0.0;
            }
        }
        for (h, (&dof, &id)) in hinges.iter().zip(dofs.iter().zip(&link_ids)) {
            multibody.damping_mut()[dof] = h.damping;
            multibody.armature_mut()[dof] = h.armature;
            if h.stiffness > 0.0 {
                multibody
                    .link_mut(id)
                    .unwrap()
                    .joint
                    .set_spring(2, h.stiffness, 0.0);
            }
        }
        Articulation {
            mb,
            root,
            pairs: bodies.to_vec(),
            link_ids,
            dofs,
            gears: hinges.iter().map(|h| h.gear).collect(),
            limits: hinges.iter().map(|h| h.limits).collect(),
            free_root,
        }
    }

    /// The number of hinges (= actuators).
    pub fn num_hinges(&self) -> usize {
        self.dofs.len()
    }

    /// The number of generalized coordinates: 3 for a free root, plus one per hinge.
    pub fn num_coords(&self) -> usize {
        self.dofs.len() + if self.free_root { 3 } else { 0 }
    }

    /// The root body.
    pub fn root(&self) -> RigidBodyHandle {
        self.root
    }

    /// The child body of hinge `i`.
    pub fn link(&self, i: usize) -> RigidBodyHandle {
        self.pairs[i].1
    }

    fn multibody<'a>(&self, world: &'a PhysicsWorld) -> &'a Multibody {
        world.multibody_joints.get_multibody(self.mb).unwrap()
    }

    /// Writes the generalized positions: (x, y, θ) of a free root's origin, then each hinge's
    /// angle (counter-clockwise, unwrapped).
    pub fn qpos(&self, world: &PhysicsWorld, out: &mut Vec<f32>) {
        let mb = self.multibody(world);
        if self.free_root {
            let c = mb.link(0).unwrap().joint().coords();
            out.extend_from_slice(&[c[0], c[1], c[2]]);
        }
        for id in &self.link_ids {
            out.push(mb.link(*id).unwrap().joint().coords()[2]);
        }
    }

    /// Writes the generalized velocities in the order of [`Articulation::qpos`] (a free
    /// root's linear part is its centre-of-mass velocity).
    pub fn qvel(&self, world: &PhysicsWorld, out: &mut Vec<f32>) {
        let v = self.multibody(world).generalized_velocity();
        if self.free_root {
            out.extend_from_slice(&[v[0], v[1], v[2]]);
        }
        for d in &self.dofs {
            out.push(v[*d]);
        }
    }

    /// Holds torque `gear[i]·action[i]` on each hinge until the next call: `+τ` on the child,
    /// `-τ` on the parent, which the multibody maps exactly onto the hinge's DoF.
    pub fn apply_torques(&self, world: &mut PhysicsWorld, action: &[f32]) {
        let bodies = &mut world.bodies;
        bodies[self.root].reset_torques(true);
        for (_, child) in &self.pairs {
            bodies[*child].reset_torques(true);
        }
        for (i, (parent, child)) in self.pairs.iter().enumerate() {
            let tau = self.gears[i] * action.get(i).copied().unwrap_or(0.0);
            bodies[*child].add_torque(tau, true);
            bodies[*parent].add_torque(-tau, true);
        }
    }

    /// Arms the limit of each hinge that could act during the next rapier step of `dt` with
    /// `solver_iterations` substeps and disarms the others. A rapier multibody limit only pushes
    /// once the joint is past it (its impulse bounds are zero inside the limits), yet costs an
    /// `LU` solve with the mass matrix every step it is armed. It is rebuilt from
    /// the current angle on every substep: with one substep only a hinge at or past a limit needs
    /// it; with more, the angle moves between substeps, so a hinge within `|q̇|·dt` plus
    /// [`LIMIT_MARGIN`] of a limit stays armed. The motion is the same; the tests check it bit
    /// for bit.
    pub fn gate_limits(&self, world: &mut PhysicsWorld, dt: f32, solver_iterations: usize) {
        let mb = world.multibody_joints.get_multibody_mut(self.mb).unwrap();
        for ((id, lim), dof) in self.link_ids.iter().zip(&self.limits).zip(&self.dofs) {
            let reach = if solver_iterations <= 1 {
                0.0
            } else {
                mb.generalized_velocity()[*dof].abs() * dt + LIMIT_MARGIN
            };
            let joint = &mut mb.link_mut(*id).unwrap().joint;
            let q = joint.coords()[2];
            let near = q - reach <= lim[0] || q + reach >= lim[1];
            joint.data.limit_axes.set(JointAxesMask::ANG_X, near);
        }
    }

    /// Moves the generalized state by `dq` and `dv` (both in the order of
    /// [`Articulation::qpos`]) and brings every link's pose up to date.
    pub fn perturb(&self, world: &mut PhysicsWorld, dq: &[f32], dv: &[f32]) {
        let mb = world.multibody_joints.get_multibody_mut(self.mb).unwrap();
        let mut disp = vec![0.0; mb.ndofs()];
        let place = |src: &[f32], dst: &mut [f32]| {
            let mut k = 0;
            if self.free_root {
                dst[..3].copy_from_slice(&src[..3]);
                k = 3;
            }
            for (j, d) in self.dofs.iter().enumerate() {
                dst[*d] = src[k + j];
            }
        };
        place(dq, &mut disp);
        mb.apply_displacements(&disp);
        let mut dvel = vec![0.0; disp.len()];
        place(dv, &mut dvel);
        let mut vel = mb.generalized_velocity_mut();
        for (i, d) in dvel.iter().enumerate() {
            vel[i] += d;
        }
        mb.forward_kinematics(&world.bodies, false);
        mb.update_rigid_bodies(&mut world.bodies, true);
    }
}

/// One link of a planar arm: a body whose frame sits at its hinge, lying along its local +x.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmLink {
    /// From this hinge to the next (m).
    pub length: f32,
    /// The radius of the link's capsule (m); 0 for a link that brings its own colliders.
    pub radius: f32,
    /// Mass (kg).
    pub mass: f32,
    /// The hinge to the previous link (its anchors are filled in by [`planar_arm`]).
    pub hinge: Hinge,
}

/// Builds a planar arm on a fixed base at `base`, stretched along +x, every link colliding with
/// `filter`. Returns the multibody and each link's body. Set the start angles with
/// [`Articulation::perturb`].
pub fn planar_arm(
    world: &mut PhysicsWorld,
    base: [f32; 2],
    links: &[ArmLink],
    filter: Group,
) -> Articulation {
    use super::physics::{self, ROBOT};
    use super::scene::Role;
    let base_body = world.insert_body(RigidBodyBuilder::fixed().translation(physics::v(base)));
    let mut parent = base_body;
    let mut x = base[0];
    let mut prev_len = 0.0;
    let mut pairs = Vec::new();
    let mut hinges = Vec::new();
    for l in links {
        x += prev_len;
        let shape = physics::capsule_mass([0.0, 0.0], [l.length, 0.0], l.radius.max(0.02), 1000.0);
        let scale = l.mass / shape.mass();
        let inertia = scale / shape.inv_principal_inertia;
        let body = world.insert_body(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(x, base[1]))
                .can_sleep(false)
                .additional_mass_properties(MassProperties::new(shape.local_com, l.mass, inertia)),
        );
        if l.radius > 0.0 {
            let c = physics::capsule_collider([0.0, 0.0], [l.length, 0.0], l.radius, Role::Robot)
                .collision_groups(physics::groups(ROBOT, filter));
            world.insert_collider(c, Some(body));
        }
        pairs.push((parent, body));
        hinges.push(Hinge {
            anchor_parent: [prev_len, 0.0],
            anchor_child: [0.0, 0.0],
            ..l.hinge
        });
        parent = body;
        prev_len = l.length;
    }
    Articulation::build(world, &pairs, &hinges)
}
