//! Defaults that differ by task, each chosen by a measurement over seeds.

use lnt_controller::{LntConfig, ResetCheckBy};

/// The default `Q_min` of a task: 80 on cliff cheetah, 10 elsewhere (the paper's scale, with
/// `Q` in [0, 100)).
///
/// Cliff cheetah's reset reward pays at least 0.1 a step for standing still anywhere (its
/// control term), so its reset critics value every upright state at 10 or more, and at
/// `Q_min` 10 the check refuses only where a fall is near, however far the cheetah has run.
/// Measured over 3 seeds with two reset attempts (`study-q-min`, `docs/results.md`): 80 was the
/// only value of 10, 40 and 80 that met all three cliff cheetah targets (hard resets, eval,
/// pit falls against the status quo); on cliff walker and pusher 40 was worse than 10.
pub fn default_q_min(env: &str) -> f32 {
    if env == lnt_envs::cliff_cheetah::NAME {
        80.0
    } else {
        10.0
    }
}

/// The default `update_scale` of a task's reset agent: where `quick` (the quick preset, whose
/// `updates_per_step` is 0.5, and a mode whose reset agent learns), 2 on cliff cheetah (an
/// update of the reset agent per env step, the paper's rate and the paper preset's); 1
/// elsewhere.
///
/// Measured over 3 seeds at cliff cheetah's `Q_min` 80 with two reset attempts
/// (`study-cheetah-reset-updates`, `docs/results.md`): fewer hard resets and pit falls and a
/// higher reward than at 1 at every seed. At `Q_min` 10 on pusher (`study-reset-updates`) it
/// was worse, and on cliff walker it brought pit falls where there were none.
pub fn default_reset_update_scale(env: &str, quick: bool) -> f64 {
    if quick && env == lnt_envs::cliff_cheetah::NAME {
        2.0
    } else {
        1.0
    }
}

/// Whether a task's Leave No Trace runs of the quick preset check actions with a fall agent
/// (`lnt.fall_check`) whose critics alone also judge the reset policy's actions once
/// [`FALL_RESET_CHECK_GRACE_STEPS`] env steps have passed (`lnt.reset_check`,
/// `lnt.reset_check_by = "fall"`): on pusher only.
///
/// Measured over 5 seeds on pusher (`study-fall-check`, `study-fall-q-min`, `docs/results.md`):
/// the pucks off the table fell from 25 to 10 in median, at 0.31× the status quo's hard resets
/// and 0.93× its reward (the paper's check: 0.24×, 0.91×). On cliff
/// cheetah and cliff walker LNT's runs fall into the pit so rarely that the fall critics refused
/// next to nothing, and the check only cost its updates; on ball in cup and peg insertion
/// nothing is irreversible. Its threshold is [`FALL_Q_MIN`].
pub fn default_fall_check(env: &str) -> bool {
    env == lnt_envs::pusher::NAME
}

/// The default fall check's `lnt.fall_q_min`: an action is refused where the fall critics see a
/// fall within about 160 steps (at γ 0.99). Measured over 5 seeds on pusher against −0.5 and
/// −0.8 (`study-fall-q-min`, `docs/results.md`): the same pucks off the table in median (10) and
/// a higher reward, and no storm of hard resets where −0.5 met one at a seed.
pub const FALL_Q_MIN: f32 = -0.2;

/// The env steps before the default fall check judges reset actions: refused from the start,
/// the reset actions of pusher's first steps end in a storm of hard resets (the fall critics,
/// having seen a few falls, refuse near everything).
pub const FALL_RESET_CHECK_GRACE_STEPS: u64 = 20_000;

/// The abort check's options beside the paper's check: with `fall_check` (a run of a task with
/// [`default_fall_check`]), the fall check and its reset check by the fall critics alone after
/// [`FALL_RESET_CHECK_GRACE_STEPS`], at [`FALL_Q_MIN`]; else none. The other fields are the defaults.
pub(super) fn default_checks(fall_check: bool) -> LntConfig {
    let off = LntConfig::default();
    if !fall_check {
        return off;
    }
    LntConfig {
        fall_check: true,
        reset_check: true,
        reset_check_by: ResetCheckBy::Fall,
        reset_check_grace_steps: FALL_RESET_CHECK_GRACE_STEPS,
        fall_q_min: FALL_Q_MIN,
        ..off
    }
}
