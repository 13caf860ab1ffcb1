//! A picture of a task's state as plain shapes in world coordinates, for the renderer: the
//! physics stays in `shared`, the drawing in the evaluator.

/// What a shape is, so a picture can colour it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Role {
    /// Ground, walls, the table, the block around the slot.
    Terrain = 0,
    /// A link of the robot.
    Robot = 1,
    /// A free object: the puck, the ball, the peg.
    Object = 2,
    /// A target drawn for reference (never collides).
    Goal = 3,
    /// Where the irreversible states are (the pit floor, off the table).
    Hazard = 4,
}

impl Role {
    /// The role a collider was tagged with; untagged colliders count as terrain.
    pub fn from_tag(tag: u128) -> Role {
        match tag {
            1 => Role::Robot,
            2 => Role::Object,
            3 => Role::Goal,
            4 => Role::Hazard,
            _ => Role::Terrain,
        }
    }
}

/// The outline of a shape, in metres.
#[derive(Clone, Debug, PartialEq)]
pub enum Geometry {
    /// A segment from `a` to `b` swept by a disc of `radius`.
    Capsule {
        /// One end of the axis.
        a: [f32; 2],
        /// The other end of the axis.
        b: [f32; 2],
        /// The radius.
        radius: f32,
    },
    /// A disc.
    Circle {
        /// Its centre.
        center: [f32; 2],
        /// Its radius.
        radius: f32,
    },
    /// A closed polygon through these corners.
    Polygon(Vec<[f32; 2]>),
    /// A line segment.
    Segment {
        /// One end.
        a: [f32; 2],
        /// The other end.
        b: [f32; 2],
    },
}

/// One shape and its role.
#[derive(Clone, Debug, PartialEq)]
pub struct Shape {
    /// Its outline.
    pub geometry: Geometry,
    /// What it is.
    pub role: Role,
}

/// A task's state drawn as shapes, with the window a picture should show.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// Every shape, terrain first.
    pub shapes: Vec<Shape>,
    /// The lower-left corner of the window (m).
    pub view_min: [f32; 2],
    /// The upper-right corner of the window (m).
    pub view_max: [f32; 2],
    /// A line of text about the state (position, rewards, flags).
    pub caption: String,
}
