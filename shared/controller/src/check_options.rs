//! The options of the checks beyond the paper's: which critics judge the reset policy's actions,
//! what a refused reset action leads to, and when the fall critics judge; and the checks of
//! every such setting of [`LntConfig`].

use crate::config::{
    AbortRecord, AbortRule, ConfigError, LntConfig, default_fall_critics, default_fall_q_min,
};
use serde::{Deserialize, Serialize};

/// Which critics judge the reset policy's actions under [`crate::LntConfig::reset_check`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ResetCheckBy {
    /// The reset critics against `Q_min` (once armed) and, with the fall check, the fall
    /// critics against `fall_q_min`.
    #[default]
    Both,
    /// The fall critics alone (needs [`crate::LntConfig::fall_check`]). When the reset critics arm,
    /// they value the reset policy's actions away from the start below `Q_min` and refuse them
    /// in a storm of hard resets (pusher at about 9k env steps, cliff cheetah at about 35k:
    /// `docs/results.md`); the fall critics refuse only what they have learned leads to a fall.
    Fall,
}

/// What follows a reset action the check refuses under [`crate::LntConfig::reset_check`]. On
/// pusher none of the replacements kept the default's reward and falls together
/// (`study-refused-reset`, `docs/results.md`): where a reset action is refused, a fall is near
/// whatever is taken instead.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ResetRefusal {
    /// The attempt fails and the env is hard reset at once, before the reset policy takes the
    /// step the critics see ending badly.
    #[default]
    HardReset,
    /// The fall agent's deterministic policy, which learns to keep the fall critics' value up,
    /// acts instead, unjudged, and the attempt goes on (a recovery policy, as in Recovery RL,
    /// Thananjeyan et al. 2021). Needs [`crate::LntConfig::fall_check`]; where the policies have no
    /// fall policy the env is hard reset as with [`ResetRefusal::HardReset`]. A refusal then
    /// costs no hard reset, so a storm of refusals (critics that have seen few falls refusing
    /// most reset actions) costs reset steps rather than hard resets.
    FallPolicy,
    /// The fall agent's deterministic action, judged by the fall critics against
    /// [`crate::LntConfig::fall_q_min`] as the refused action was: taken if they approve it, the attempt
    /// going on; refused too, the env is hard reset as with [`ResetRefusal::HardReset`]. No
    /// action the check refuses is ever taken. Needs [`crate::LntConfig::fall_check`].
    CheckedFallPolicy,
    /// Actions drawn near the refused one are judged by the fall critics in turn (perturbations
    /// of growing size, then draws from the whole action box: [`crate::Policies::alternative_actions`])
    /// and the first they approve is taken, the attempt going on; where they approve none, the
    /// one they value highest (rejection sampling of a safe action, as in SQRL, Srinivasan et
    /// al. 2020, with the safest draw where none is safe). A refusal never costs a hard reset,
    /// and the action taken is the nearest approved one found, not another policy's. Needs
    /// [`crate::LntConfig::fall_check`]; where the policies draw none the env is hard reset as
    /// with [`ResetRefusal::HardReset`].
    Resampled,
    /// As [`ResetRefusal::Resampled`], but only an action the fall critics approve is taken:
    /// where they approve none of the drawn ones, the env is hard reset as with
    /// [`ResetRefusal::HardReset`]. No action the check refuses is ever taken, and a refusal
    /// costs a hard reset only where no drawn action near it is approved. Needs
    /// [`crate::LntConfig::fall_check`].
    CheckedResampled,
    /// The attempt ends as a failed one, as an attempt that timed out does: the env is hard
    /// reset only when it is the N-th failure in a row (`reset_attempts`, Algorithm 1's rule),
    /// else the next forward episode begins where the refused action was proposed. No refused
    /// action is taken, and a storm of refusals costs a hard reset per N of them, not one each.
    /// On pusher, judging from the start, the falls came back with it (`docs/results.md`).
    FailedAttempt,
}

/// When the fall critics judge under [`crate::LntConfig::fall_check`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FallArming {
    /// From the first snapshot on: fresh, they value everything near 0 and refuse nothing.
    #[default]
    Always,
    /// Only with the snapshots whose fall critics approve the reset policy's action in the
    /// initial state, as the reset critics arm (the premise of the paper's safety argument: the
    /// start is safe). Critics that generalize from their first falls to the start itself would
    /// refuse the actions there and near it, each refused reset action a hard reset back to it.
    SafeStart,
}

/// Whose action at `s'` the fall critics' TD targets bootstrap from under
/// [`crate::LntConfig::fall_check`], and so whose falls they value.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FallBackup {
    /// The fall agent's own target actor, which learns to keep their value up: the chance of a
    /// fall under a policy that steers clear of falls as well as it has learned to.
    #[default]
    FallAgent,
    /// The reset agent's target actor: the chance of a fall if the reset policy acts from the
    /// next state on, the question the check asks of an action (can the reset policy take over
    /// from where it leads?) and the policy whose actions the reset check judges. On pusher the
    /// young reset policy's falls taught them to hold the start for lost: storms of early
    /// aborts that starved the forward policy, and of refused reset actions (`study-fall-backup`,
    /// `docs/results.md`).
    ResetPolicy,
    /// The reset agent's target actor until the reset check starts judging reset actions
    /// ([`crate::LntConfig::reset_check_grace_steps`], which must be set), the fall agent's
    /// after: critics of the young reset policy's falls while it is young and unjudged, and of a
    /// policy that steers clear of falls once they judge the reset policy's actions too (valuing
    /// its own falls there, they refused them in storms).
    ResetPolicyFirst,
}

impl FallBackup {
    /// The name the configuration spells.
    pub fn name(self) -> &'static str {
        match self {
            FallBackup::FallAgent => "fall-agent",
            FallBackup::ResetPolicy => "reset-policy",
            FallBackup::ResetPolicyFirst => "reset-policy-first",
        }
    }

    /// Whether the fall critics bootstrap from the reset policy's actions after `env_steps`.
    pub fn by_reset_policy(self, env_steps: u64, reset_check_grace_steps: u64) -> bool {
        match self {
            FallBackup::FallAgent => false,
            FallBackup::ResetPolicy => true,
            FallBackup::ResetPolicyFirst => env_steps < reset_check_grace_steps,
        }
    }
}

impl FallArming {
    /// The name the configuration spells.
    pub fn name(self) -> &'static str {
        match self {
            FallArming::Always => "always",
            FallArming::SafeStart => "safe-start",
        }
    }
}

impl ResetRefusal {
    /// The name the configuration spells.
    pub fn name(self) -> &'static str {
        match self {
            ResetRefusal::HardReset => "hard-reset",
            ResetRefusal::FallPolicy => "fall-policy",
            ResetRefusal::CheckedFallPolicy => "checked-fall-policy",
            ResetRefusal::Resampled => "resampled",
            ResetRefusal::CheckedResampled => "checked-resampled",
            ResetRefusal::FailedAttempt => "failed-attempt",
        }
    }
}

impl LntConfig {
    /// The fall critics' threshold for the reset policy's actions: `reset_fall_q_min`, else
    /// `fall_q_min`.
    pub fn reset_fall_threshold(&self) -> f32 {
        self.reset_fall_q_min.unwrap_or(self.fall_q_min)
    }

    /// Checks the settings of these checks: a setting of a check that is off would be ignored
    /// without a word, so it is named.
    pub(crate) fn validate_checks(&self) -> Result<(), ConfigError> {
        let err = |m: String| Err(ConfigError(m));
        if self.reset_check_grace_steps > 0 && !self.reset_check {
            return err(format!(
                "reset_check_grace_steps {} delays the reset check, which is off: set reset_check = true or drop it",
                self.reset_check_grace_steps
            ));
        }
        if !self.reset_check_in_reset_region && !self.reset_check {
            return err("reset_check_in_reset_region = false exempts S_reset from the reset check, which is off: set reset_check = true or drop it".into());
        }
        if self.reset_check_by == ResetCheckBy::Fall && !(self.reset_check && self.fall_check) {
            return err(
                "reset_check_by = \"fall\" lets the fall critics alone judge the reset actions: it needs reset_check = true and fall_check = true".into(),
            );
        }
        if self.reset_refusal_record != AbortRecord::Nothing && !self.reset_check {
            return err(
                "reset_refusal_record teaches the reset agent the reset actions the reset check refuses, which is off: set reset_check = true or drop it".into(),
            );
        }
        if self.reset_refusal == ResetRefusal::FailedAttempt && !self.reset_check {
            return err("reset_refusal = \"failed-attempt\" ends an attempt whose action the reset check refuses, which is off: set reset_check = true or drop it".into());
        }
        if !matches!(
            self.reset_refusal,
            ResetRefusal::HardReset | ResetRefusal::FailedAttempt
        ) && !(self.reset_check && self.fall_check)
        {
            return err(format!(
                "reset_refusal = {:?} replaces a refused reset action by one the fall agent chooses: it needs reset_check = true and fall_check = true",
                self.reset_refusal.name()
            ));
        }
        if let Some(m) = self.reset_fall_margin {
            if !(0.0..1.0).contains(&m) {
                return err(format!(
                    "reset_fall_margin must lie in [0, 1) (a difference of fall values), got {m}"
                ));
            }
            if !(self.reset_check && self.fall_check) {
                return err("reset_fall_margin relaxes the fall critics' refusals of reset actions: it needs reset_check = true and fall_check = true".into());
            }
        }
        if let Some(w) = self.reset_actor_fall_weight {
            if !(w.is_finite() && w > 0.0) {
                return err(format!(
                    "reset_actor_fall_weight must be a positive number (the fall critics' weight in the reset actor's objective), got {w}"
                ));
            }
            if !self.fall_check {
                return err("reset_actor_fall_weight weighs the fall critics' value in the reset actor's objective: it needs fall_check = true".into());
            }
        }
        if self.reset_actor_fall_hinge && self.reset_actor_fall_weight.is_none() {
            return err("reset_actor_fall_hinge shapes the term reset_actor_fall_weight adds to the reset actor's objective, which is unset: set the weight or drop the hinge".into());
        }
        if let Some(q) = self.reset_fall_q_min {
            if !(q > -1.0 && q < 0.0) {
                return err(format!(
                    "reset_fall_q_min must lie between -1 and 0 (the fall critics' values), got {q}"
                ));
            }
            if !(self.reset_check && self.fall_check) {
                return err("reset_fall_q_min is the fall critics' threshold for reset actions: it needs reset_check = true and fall_check = true".into());
            }
        }
        if self.fall_backup == FallBackup::ResetPolicyFirst
            && !(self.reset_check && self.reset_check_grace_steps > 0)
        {
            return err("fall_backup = \"reset-policy-first\" switches to the fall agent's actions when the reset check starts: it needs reset_check = true and reset_check_grace_steps > 0".into());
        }
        if let Some(g) = self.fall_gamma
            && !(g > 0.0 && g < 1.0)
        {
            return err(format!("fall_gamma must lie in (0, 1), got {g}"));
        }
        if let Some(n) = self.fall_backup_draws
            && !(1..=64).contains(&n)
        {
            return err(format!("fall_backup_draws must lie in [1, 64], got {n}"));
        }
        if let Some(n) = self.fall_updates
            && !(1..=16).contains(&n)
        {
            return err(format!("fall_updates must lie in [1, 16], got {n}"));
        }
        if !self.fall_check
            && (self.fall_q_min != default_fall_q_min()
                || self.fall_critics != default_fall_critics()
                || self.fall_arming != FallArming::Always
                || self.fall_gamma.is_some()
                || self.fall_rule.is_some()
                || self.fall_backup_draws.is_some()
                || self.fall_updates.is_some()
                || self.fall_backup != FallBackup::FallAgent)
        {
            return err(format!(
                "fall_q_min {}, fall_critics {}, fall_arming {:?}, fall_gamma {:?}, fall_rule {:?}, fall_backup_draws {:?}, fall_updates {:?} and fall_backup {:?} are settings of the fall check, which is off: set fall_check = true or drop them",
                self.fall_q_min,
                self.fall_critics,
                self.fall_arming.name(),
                self.fall_gamma,
                self.fall_rule.map(AbortRule::name),
                self.fall_backup_draws,
                self.fall_updates,
                self.fall_backup.name()
            ));
        }
        Ok(())
    }
}
