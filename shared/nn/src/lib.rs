//! `lnt-nn`: network inference: what actors and the evaluator compute from an agent's parameters.
//!
//! - [`layout`]: the flat, member-major parameter arena of an agent (one actor and `K` critics)
//!   and its fingerprint.
//! - [`tanh`]: the fast rational tanh of every hidden layer, with its error bound.
//! - [`kernels`]: batch-1 `y += W·x` over f32 or int8 weights, and a dot product.
//! - [`infer`]: the policy's action and one critic's `Q(s, a)` at batch 1.
//! - [`ensemble`]: the reset ensemble's `Q(s, a)` for the abort check, from an int8 copy of the
//!   weights, keeping the abort decision equal to the f32 one.
//! - [`int8`]: exact int8 matrix-vector products (AVX-512 VNNI where the CPU has it).
//! - [`margin`]: how far an int8 `Q(s, a)` can be from the f32 one.
//! - [`snapshot`]: the parameters the learner publishes (the forward policy, the reset agent).
//! - [`noise`]: exploration noise (Ornstein–Uhlenbeck and Gaussian).
//!
//! Training (batched forward and backward passes, Adam, targets) lives in the learner.

pub mod ensemble;
pub mod infer;
pub mod int8;
pub mod kernels;
pub mod layout;
pub mod margin;
pub mod noise;
pub mod snapshot;
pub mod tanh;
pub mod value_offset;

pub use ensemble::{AbortCheck, QEnsemble};
pub use infer::{PolicyNet, Scratch, actor_action, critic_value};
pub use layout::{ActionAt, Activation, AgentLayout, Dense, MemberLayout, NetDims};
pub use value_offset::ValueOffset;
