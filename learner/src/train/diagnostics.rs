//! What the learner measures of its reset ensemble for the metrics, beside training: the
//! spread of the critics' values on recent entries.

use super::learner::Learner;
use iceoryx2::service::Service;
use lnt_controller::Phase;
use lnt_nn::{Scratch, critic_value};
use lnt_shared::ipc::messages::flags;

/// The mean spread (standard deviation over the ensemble) of the reset critics' Q on up to
/// `n` recent entries of the replay.
pub fn reset_q_spread<S: Service>(learner: &Learner<S>, n: usize) -> Option<f64> {
    let len = learner.replay().len();
    if len == 0 || !learner.schedule().learns(Phase::Reset) {
        return None;
    }
    // The f32 critics straight from the arena: the int8 copy an actor's ensemble builds
    // would cost more than the values.
    let layout = &learner.layout().reset;
    let params = learner.agents().1.acting_params();
    let mut scratch = Scratch::new(layout.dims);
    let (mut sum, mut count, mut q) = (0.0, 0, Vec::new());
    for i in len.saturating_sub(n)..len {
        let e = learner.replay().get(i);
        if e.has(flags::ABORT) {
            continue;
        }
        q.clear();
        q.extend((0..layout.critics).map(|k| {
            critic_value(
                &layout.critic,
                layout.critic_params(&params, k),
                e.obs,
                e.action,
                &mut scratch,
            )
        }));
        let mean = q.iter().map(|&v| f64::from(v)).sum::<f64>() / q.len() as f64;
        let var = q.iter().map(|&v| (f64::from(v) - mean).powi(2)).sum::<f64>() / q.len() as f64;
        sum += var.sqrt();
        count += 1;
    }
    (count > 0).then(|| sum / f64::from(count))
}
