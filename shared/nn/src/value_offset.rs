//! A value of the state added to every value an ensemble reports (see
//! [`super::QEnsemble::with_offset`]).

use std::sync::Arc;

/// A value of the state added to every critic's output: what critics trained on a shaped reward
/// leave out of `Q` (a reset agent with potential shaping learns `Q − w·Φ(s)`).
#[derive(Clone)]
pub struct ValueOffset(Arc<dyn Fn(&[f32]) -> f32 + Send + Sync>);

impl ValueOffset {
    /// The offset `f(obs)`.
    pub fn new(f: impl Fn(&[f32]) -> f32 + Send + Sync + 'static) -> Self {
        ValueOffset(Arc::new(f))
    }

    /// Its value in the state `obs`.
    pub fn at(&self, obs: &[f32]) -> f32 {
        (self.0)(obs)
    }
}

impl std::fmt::Debug for ValueOffset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ValueOffset(..)")
    }
}
