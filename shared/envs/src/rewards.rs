//! The reward terms of the five tasks, each in [0, 1] (paper App. F.3). The formulas each task
//! combines them into are in [`super::spec`].

use super::task::ResetLocation;

/// The weight of the control term in every reward: `r = (1 - W)·g(s) + W·control(a)`.
pub const CONTROL_WEIGHT: f32 = 0.1;

/// dm_control's `tolerance` with the `tanh_squared` sigmoid: 1 inside `[lo, hi]`, falling to
/// `value_at_margin` at distance `margin` outside the bounds, and on towards 0.
pub fn tolerance(x: f32, lo: f32, hi: f32, margin: f32, value_at_margin: f32) -> f32 {
    if (lo..=hi).contains(&x) {
        return 1.0;
    }
    let d = if x < lo { lo - x } else { x - hi } / margin;
    let scale = (1.0 - value_at_margin).sqrt().atanh();
    let t = (d * scale).tanh();
    (1.0 - t * t).clamp(0.0, 1.0)
}

/// A distance made a score in [0, 1]: 1 at 0, falling linearly to 0 at `scale` and beyond.
/// The paper's "negative Euclidean distance", normalized.
pub fn closeness(distance: f32, scale: f32) -> f32 {
    (1.0 - distance / scale).clamp(0.0, 1.0)
}

/// The paper's control penalty, made a score: `1 - ‖a‖/√d` for `a` in [-1, 1]^d, so 1 for
/// no action and 0 for full action on every actuator.
pub fn control(action: &[f32]) -> f32 {
    if action.is_empty() {
        return 1.0;
    }
    let n2: f32 = action.iter().map(|a| a * a).sum();
    (1.0 - (n2 / action.len() as f32).sqrt()).clamp(0.0, 1.0)
}

/// A state score `g` and an action combined into a reward in [0, 1].
pub fn with_control(g: f32, action: &[f32]) -> f32 {
    let r = (1.0 - CONTROL_WEIGHT) * g.clamp(0.0, 1.0) + CONTROL_WEIGHT * control(action);
    r.clamp(0.0, 1.0)
}

/// The cliff tasks' "distance from the origin along x", normalized. `far` falls linearly from 1
/// at the start to 0 at the cliff edge (`cliff` m away); [`ResetLocation::NearStart`] scores
/// `0.75·near + 0.25·far`, where `near` is 1 within 0.5 m of the start and 0 beyond 1.5 m (dense
/// all the way to the edge, above 0.7 only within about 0.9 m of the start);
/// [`ResetLocation::Linear`] scores `far` alone.
pub fn location(x: f32, cliff: f32, shape: ResetLocation) -> f32 {
    let far = closeness(x.abs(), cliff);
    match shape {
        ResetLocation::NearStart => 0.75 * closeness((x.abs() - 0.5).max(0.0), 1.0) + 0.25 * far,
        ResetLocation::Linear => far,
    }
}

/// A task's reset potential `Φ(s)` in [0, 1]: how close the state is to the start, as the
/// paper measures every reset reward ("the Euclidean distance between certain dimensions of the
/// current observation and a reference start observation", App. F.2), made a [`closeness`]:
/// 1 at the start, 0 at `scale` and beyond. A reset agent with `potential_shaping` w learns on
/// `r_r + w·(γ·Φ(s') − Φ(s))` (Ng, Harada & Russell 1999: the same optimal policies, a reward
/// for every step made toward the start).
#[derive(Clone, Debug, PartialEq)]
pub struct ResetPotential {
    /// The observation's entries measured.
    pub dims: Vec<usize>,
    /// Their values at the start.
    pub start: Vec<f32>,
    /// The distance at which `Φ` reaches 0.
    pub scale: f32,
}

impl ResetPotential {
    /// `Φ(obs)`; entries past the observation's end count as at the start.
    pub fn value(&self, obs: &[f32]) -> f32 {
        let d2: f32 = self
            .dims
            .iter()
            .zip(&self.start)
            .map(|(&i, &s0)| obs.get(i).map_or(0.0, |v| (v - s0).powi(2)))
            .sum();
        closeness(d2.sqrt(), self.scale)
    }
}

/// The reset reward of a state measured against a reset target other than the start: for a
/// reset agent conditioned on its target (hindsight relabeling, Andrychowicz et al. 2017).
/// `reward(obs, action, target)` is the task's `r_r` of the state observed as `obs` after
/// `action`, with `target` in place of the start's values of the observation entries `dims`;
/// at `target = start` it is the task's own `r_r`.
#[derive(Clone, Debug)]
pub struct ResetGoal {
    /// The observation entries the target names (the achieved target of a state is its values
    /// of them).
    pub dims: Vec<usize>,
    /// The reset task's own target: their values at the start.
    pub start: Vec<f32>,
    /// The reset reward against a target.
    pub reward: fn(obs: &[f32], action: &[f32], target: &[f32]) -> f32,
}

impl ResetGoal {
    /// The target a state observed as `obs` achieves.
    pub fn achieved(&self, obs: &[f32], out: &mut Vec<f32>) {
        out.clear();
        out.extend(self.dims.iter().map(|&i| obs[i]));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tolerance_is_one_inside_and_value_at_margin_at_the_margin() {
        assert_eq!(tolerance(10.0, 9.0, 11.0, 7.0, 0.05), 1.0);
        assert!((tolerance(2.0, 9.0, 11.0, 7.0, 0.05) - 0.05).abs() < 1e-4);
        assert!((tolerance(18.0, 9.0, 11.0, 7.0, 0.05) - 0.05).abs() < 1e-4);
        assert!(tolerance(0.0, 9.0, 11.0, 7.0, 0.05) < 0.05);
    }

    #[test]
    fn control_and_closeness_span_zero_to_one() {
        assert_eq!(control(&[0.0, 0.0]), 1.0);
        assert_eq!(control(&[1.0, -1.0]), 0.0);
        assert!((control(&[1.0, 0.0, 0.0, 0.0]) - 0.5).abs() < 1e-6);
        assert_eq!(closeness(0.0, 0.6), 1.0);
        assert_eq!(closeness(0.9, 0.6), 0.0);
        assert_eq!(with_control(1.0, &[0.0]), 1.0);
        assert_eq!(with_control(0.0, &[1.0]), 0.0);
        assert!((with_control(1.0, &[1.0]) - 0.9).abs() < 1e-6);
    }

    #[test]
    fn location_is_dense_to_the_cliff_and_high_only_near_the_start() {
        const NEAR: ResetLocation = ResetLocation::NearStart;
        assert_eq!(location(0.0, 14.0, NEAR), 1.0);
        assert_eq!(location(0.5, 14.0, NEAR), 0.75 + 0.25 * (1.0 - 0.5 / 14.0));
        assert!(location(0.85, 14.0, NEAR) > 0.7 && location(1.0, 14.0, NEAR) < 0.7);
        assert!(location(5.0, 14.0, NEAR) > location(10.0, 14.0, NEAR));
        assert!(location(10.0, 14.0, NEAR) > 0.0);
        assert_eq!(location(14.5, 14.0, NEAR), 0.0);
        assert_eq!(location(-3.0, 14.0, NEAR), location(3.0, 14.0, NEAR));
    }

    #[test]
    fn the_linear_location_has_one_slope_to_the_cliff() {
        const LINEAR: ResetLocation = ResetLocation::Linear;
        assert_eq!(location(0.0, 14.0, LINEAR), 1.0);
        assert!((location(7.0, 14.0, LINEAR) - 0.5).abs() < 1e-6);
        assert!((location(-3.5, 14.0, LINEAR) - 0.75).abs() < 1e-6);
        assert_eq!(location(14.5, 14.0, LINEAR), 0.0);
        assert!(location(4.0, 14.0, LINEAR) > location(4.0, 14.0, ResetLocation::NearStart));
    }

    #[test]
    fn the_reset_potential_is_one_at_the_start_and_falls_with_the_distance() {
        let p = ResetPotential {
            dims: vec![1, 2],
            start: vec![0.5, -0.5],
            scale: 2.0,
        };
        assert_eq!(p.value(&[9.0, 0.5, -0.5]), 1.0);
        assert!((p.value(&[9.0, 0.5 + 0.6, -0.5 - 0.8]) - 0.5).abs() < 1e-6);
        assert_eq!(p.value(&[0.0, 3.0, -0.5]), 0.0);
        assert!(p.value(&[0.0, 1.0, -0.5]) > p.value(&[0.0, 1.5, -0.5]));
    }
}
