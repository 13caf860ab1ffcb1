//! The configuration of the Leave No Trace controller.

pub use super::check_options::{FallArming, FallBackup, ResetCheckBy, ResetRefusal};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Which training protocol the controller runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// Leave No Trace: forward episodes with early aborts, reset episodes, hard resets only after
    /// failed reset attempts.
    Lnt,
    /// The usual episodic RL: the forward policy only, a hard reset after every forward episode.
    StatusQuo,
    /// The non-episodic baseline of §6.1: forward episodes back to back, never a reset.
    ForwardOnly,
    /// The insert-only baseline of §6.6, for tasks whose skill is the reset: the reset policy
    /// only, episodically, a hard reset after every reset episode (success or `T_r` steps) to
    /// the task's start away from `S_reset` (`task.start = "away"`).
    ResetOnly,
}

impl Mode {
    /// Whether the reset agent acts and learns.
    pub fn trains_reset(self) -> bool {
        matches!(self, Mode::Lnt | Mode::ResetOnly)
    }

    /// Whether the forward agent acts and learns.
    pub fn trains_forward(self) -> bool {
        self != Mode::ResetOnly
    }
}

/// How the reset ensemble's Q-values of a proposed action fold into the one value compared with
/// `Q_min` (paper §4.4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AbortRule {
    /// Never abort.
    None,
    /// Optimistic: abort only if every member is below `Q_min` (max).
    Max,
    /// Realistic: abort if the mean is below `Q_min`.
    Mean,
    /// Pessimistic: abort if any member is below `Q_min` (min).
    Min,
}

impl AbortRule {
    /// Folds the ensemble's values. `None` and an empty ensemble give +inf (never below `Q_min`);
    /// a NaN member makes the result NaN, which the controller treats as an abort.
    pub fn fold(self, q: &[f32]) -> f32 {
        if q.is_empty() {
            return f32::INFINITY;
        }
        if q.iter().any(|v| v.is_nan()) && self != AbortRule::None {
            return f32::NAN;
        }
        match self {
            AbortRule::None => f32::INFINITY,
            AbortRule::Max => q.iter().copied().fold(f32::NEG_INFINITY, f32::max),
            AbortRule::Min => q.iter().copied().fold(f32::INFINITY, f32::min),
            AbortRule::Mean => q.iter().sum::<f32>() / q.len() as f32,
        }
    }

    /// Folds `q` and tells whether the proposed action is approved: the folded value is at least
    /// `q_min` (a NaN is never an approval). Returns the decision and the folded value.
    pub fn approves(self, q: &[f32], q_min: f32) -> (bool, f32) {
        let folded = self.fold(q);
        (folded >= q_min, folded)
    }

    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            AbortRule::None => "none",
            AbortRule::Max => "max",
            AbortRule::Mean => "mean",
            AbortRule::Min => "min",
        }
    }
}

impl fmt::Display for AbortRule {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for AbortRule {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "none" => Ok(AbortRule::None),
            "max" | "optimistic" => Ok(AbortRule::Max),
            "mean" | "realistic" => Ok(AbortRule::Mean),
            "min" | "pessimistic" => Ok(AbortRule::Min),
            _ => Err(format!(
                "unknown abort rule '{s}' (expected none, max, mean or min)"
            )),
        }
    }
}

impl FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "lnt" => Ok(Mode::Lnt),
            "status-quo" => Ok(Mode::StatusQuo),
            "forward-only" => Ok(Mode::ForwardOnly),
            "reset-only" => Ok(Mode::ResetOnly),
            _ => Err(format!(
                "unknown mode '{s}' (expected lnt, status-quo, forward-only or reset-only)"
            )),
        }
    }
}

impl Mode {
    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Lnt => "lnt",
            Mode::StatusQuo => "status-quo",
            Mode::ForwardOnly => "forward-only",
            Mode::ResetOnly => "reset-only",
        }
    }
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for HardResetRule {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "interleaved" => Ok(HardResetRule::Interleaved),
            "back-to-back" => Ok(HardResetRule::BackToBack),
            _ => Err(format!(
                "unknown hard reset rule '{s}' (expected interleaved or back-to-back)"
            )),
        }
    }
}

impl FromStr for AbortRecord {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "zero-terminal" => Ok(AbortRecord::ZeroTerminal),
            "nothing" => Ok(AbortRecord::Nothing),
            _ => Err(format!(
                "unknown abort record '{s}' (expected zero-terminal or nothing)"
            )),
        }
    }
}

/// When failed reset attempts call for a hard reset. With one attempt both rules are the same.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum HardResetRule {
    /// The paper's Algorithm 1: a hard reset when none of the last N reset episodes ended in
    /// `S_reset`, with a forward episode run (from wherever the failed reset stopped) between
    /// them.
    Interleaved,
    /// N reset attempts back to back, then a hard reset (the reading of later reimplementations).
    BackToBack,
}

/// What the forward agent learns from an aborted action (which was never executed).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AbortRecord {
    /// Record `(s, a)` for the forward agent as a zero-reward terminal: "this action ends the try
    /// with nothing". With forward rewards in [0, 1] this teaches the forward agent to avoid what
    /// gets aborted. The reset agent never sees it.
    ZeroTerminal,
    /// Record nothing: the forward agent never learns of the abort.
    Nothing,
}

/// The knobs of Algorithm 1.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LntConfig {
    /// The protocol.
    pub mode: Mode,
    /// `T_f`: the most env steps in one forward episode.
    pub forward_steps: u32,
    /// `T_r`: the most env steps in one reset attempt.
    pub reset_steps: u32,
    /// How the reset ensemble's values fold (only in [`Mode::Lnt`]).
    pub abort_rule: AbortRule,
    /// `Q_min`: a forward action whose folded reset Q-value is below this is aborted.
    pub q_min: f32,
    /// `r_min`: `S_reset = {s : r_r(s) > r_min}`.
    pub reset_reward_min: f32,
    /// `N`: failed reset attempts before a hard reset.
    pub reset_attempts: u32,
    /// How the N attempts are counted.
    pub hard_reset_rule: HardResetRule,
    /// What the forward agent learns from an abort.
    pub abort_record: AbortRecord,
    /// How many abort states the controller keeps (the count goes on past it).
    pub abort_log_capacity: usize,
    /// Env steps of this controller before the abort check starts. Freshly initialized critics
    /// value every action near 0, below any useful `Q_min`: checked from the first step, every
    /// forward action would be refused and the reset agent would never see a transition to learn
    /// from. A grace of the reset agent's warm-up lets it learn first (0: check from the start).
    #[serde(default)]
    pub abort_grace_steps: u64,
    /// Env steps every reset attempt takes before it may end in `S_reset`. With 0 an attempt
    /// begun in `S_reset` succeeds at once; an action refused there then meets the same state
    /// again and again without an env step (a live-lock of refusals, each one a record for the
    /// forward agent), until the critics move. Algorithm 1 and LNT's code take at least one reset
    /// step (1), which spends budget on the refusals and gives the reset agent data at the
    /// states where they happen.
    #[serde(default)]
    pub reset_min_steps: u32,
    /// Whether the abort check also judges the reset policy's actions (only in [`Mode::Lnt`],
    /// once the check is armed, and not before the env's first step after a hard reset, where a
    /// refusal would only hard reset it to the same state again). A reset action whose folded reset value is below `Q_min` is not
    /// taken: the reset critics say that not even the reset policy gets back from where it
    /// leads, so the attempt fails and the env is hard reset at once, before the reset policy
    /// itself enters an irreversible state (which would end in a hard reset too); with the fall
    /// check the fall critics judge them too, and [`LntConfig::reset_check_by`] can leave them
    /// to the fall critics alone. The paper checks forward actions only (`false`).
    #[serde(default)]
    pub reset_check: bool,
    /// Env steps of this controller before [`LntConfig::reset_check`] starts judging reset
    /// actions (besides the forward check's own arming). The critics that first value the start
    /// above `Q_min` still value the reset policy's actions elsewhere below it, and a check of
    /// them from then on refuses them in a storm of hard resets (`docs/results.md`).
    #[serde(default)]
    pub reset_check_grace_steps: u64,
    /// Whether [`LntConfig::reset_check`] judges reset actions in `S_reset` too (the default).
    /// There a refusal hard resets the env to about where it is: where critics that have seen
    /// a few falls refuse the actions near the start, an attempt begun there by an abort takes
    /// its one step (`reset_min_steps`), is refused and hard reset, again and again (a storm of
    /// hard resets). `false` judges only outside `S_reset`.
    #[serde(default = "judged")]
    pub reset_check_in_reset_region: bool,
    /// Which critics judge the reset actions under [`LntConfig::reset_check`] (default both).
    #[serde(default)]
    pub reset_check_by: ResetCheckBy,
    /// What a refused reset action leads to under [`LntConfig::reset_check`] (default a hard
    /// reset).
    #[serde(default)]
    pub reset_refusal: ResetRefusal,
    /// What the reset agent learns from a reset action the check refused (one that ended the
    /// attempt): nothing (the default; its policy goes on proposing what the
    /// check refuses), or, as the forward agent learns an aborted action by `abort_record`, a
    /// zero-reward terminal, so that its policy learns to avoid what the check refuses. The fall
    /// agent never learns from it. Needs `reset_check`. On pusher it did not stop the storm of
    /// refusals of a check from the start (`study-taught-refusals`, `docs/results.md`).
    #[serde(default = "no_record")]
    pub reset_refusal_record: AbortRecord,
    /// Under [`LntConfig::reset_check`], a reset action the fall critics refuse is refused only if
    /// its folded fall value is also this much below the best of the fall agent's own action and
    /// the actions drawn near it ([`crate::Policies::alternative_actions`]): critics that have
    /// seen a few falls and value every action near the start alike refuse none of them, and
    /// those that see a clearly safer action still refuse. Unset (the default), the threshold
    /// alone decides. Needs `reset_check` and `fall_check`. On pusher the pardons let the falls
    /// through (`study-fall-margin`, `docs/results.md`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reset_fall_margin: Option<f32>,
    /// Whether a second ensemble, the learner's fall critics, judges the same actions as the
    /// reset critics (the forward actions, and with [`LntConfig::reset_check`] the reset ones):
    /// an action whose folded fall value is below [`LntConfig::fall_q_min`] is refused as the
    /// reset critics' refusals are. The fall critics learn `−1` on entering a state the task
    /// flags irreversible, as its end, and 0 on every other step; their value is about minus the
    /// discounted chance of a fall even when acting to avoid one. They need no arming: fresh,
    /// they value everything near 0 and refuse nothing. The paper has no such check (`false`).
    #[serde(default)]
    pub fall_check: bool,
    /// The fall critics' threshold, in `(−1, 0)`: `−0.5` refuses an action after which even the
    /// best avoiding policy falls within about 70 steps at γ 0.99.
    #[serde(default = "default_fall_q_min")]
    pub fall_q_min: f32,
    /// The fall critics' threshold for the reset policy's actions under
    /// [`LntConfig::reset_check`] (unset: [`LntConfig::fall_q_min`]). A refused reset action
    /// costs a hard reset, a refused forward action only an abort: a lower threshold refuses a
    /// reset action only where the fall is nearer or surer.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reset_fall_q_min: Option<f32>,
    /// How the fall critics' values fold (with [`LntConfig::fall_check`]; unset, by
    /// [`LntConfig::abort_rule`]). With few falls seen, one pessimistic critic refuses under
    /// `min`; `mean` and `max` ask more of them to agree.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fall_rule: Option<AbortRule>,
    /// When the fall critics judge (with [`LntConfig::fall_check`]; default always).
    #[serde(default)]
    pub fall_arming: FallArming,
    /// Critics in the learner's fall ensemble (with [`LntConfig::fall_check`]).
    #[serde(default = "default_fall_critics")]
    pub fall_critics: usize,
    /// The fall agent's discount (with [`LntConfig::fall_check`]; unset, the reset agent's). A
    /// shorter horizon values only the falls near in time, as Recovery RL's safety critic, with
    /// a discount of its own (Thananjeyan et al. 2021); [`LntConfig::fall_q_min`] then refuses a fall
    /// within about `ln(−fall_q_min) / ln(fall_gamma)` steps. On pusher at 0.9, judging from the
    /// start, it halved the pucks off the table and stormed with refusals at three seeds of five
    /// (`study-fall-gamma`, `docs/results.md`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fall_gamma: Option<f32>,
    /// The fall agent's TD targets from the best of this many actions (with
    /// [`LntConfig::fall_check`]; unset, the reset agent's `backup_draws`, 1: the fall agent's
    /// target actor's action alone). Its critics then value an action by the chance of a fall
    /// after it even when avoiding one, where the untrained fall actor's own action may fall.
    /// On pusher at 8 the storms of refusals stayed (`study-fall-gamma`, `docs/results.md`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fall_backup_draws: Option<usize>,
    /// The fall agent's updates per update of the reset agent (with [`LntConfig::fall_check`];
    /// unset, 1): critics that have seen a few falls refine what they learned from them sooner.
    /// On pusher at 4 one seed's storm went, another's grew (`study-fall-gamma`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fall_updates: Option<u32>,
    /// Whose falls the fall critics value (with [`LntConfig::fall_check`]; default the fall
    /// agent's own policy's).
    #[serde(default)]
    pub fall_backup: FallBackup,
    /// `λ`, the weight of the fall critics' value in the reset actor's objective (with
    /// [`LntConfig::fall_check`]; unset, none): the reset actor maximizes
    /// `Q_reset + λ·min_k Q_fall,k`, steering away from falls before a check must refuse them, as
    /// a safety critic's Lagrangian term does with a fixed multiplier (SQRL, Srinivasan et al.
    /// 2020). The fall critics' value is about minus the discounted chance of a fall, so
    /// `λ = 1/(1−γ) = 100` prices a fall at the whole discounted reset return. On pusher at 30
    /// and 100 the reset actor kept away from the puck and stopped resetting, and the puck went
    /// off as often (`study-reset-actor-fall`, `docs/results.md`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reset_actor_fall_weight: Option<f32>,
    /// With [`LntConfig::reset_actor_fall_weight`]: the term only where the fall critics' value
    /// is below the reset check's threshold ([`LntConfig::reset_fall_threshold`]), a penalty
    /// `λ·(threshold − min_k Q_fall,k)` for proposing what the check refuses and none elsewhere
    /// (a penalty method for the per-state constraint the check enforces), instead of the value
    /// weighed in everywhere (`false`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub reset_actor_fall_hinge: bool,
}

fn judged() -> bool {
    true
}

fn no_record() -> AbortRecord {
    AbortRecord::Nothing
}

pub(crate) fn default_fall_q_min() -> f32 {
    -0.5
}

pub(crate) fn default_fall_critics() -> usize {
    2
}

impl Default for LntConfig {
    /// The paper's continuous-task settings: `Q_min` 10 with the min rule, `r_min` 0.7, one reset
    /// attempt, 100-step episodes.
    fn default() -> Self {
        LntConfig {
            mode: Mode::Lnt,
            forward_steps: 100,
            reset_steps: 100,
            abort_rule: AbortRule::Min,
            q_min: 10.0,
            reset_reward_min: 0.7,
            reset_attempts: 1,
            hard_reset_rule: HardResetRule::Interleaved,
            abort_record: AbortRecord::ZeroTerminal,
            abort_log_capacity: 100_000,
            abort_grace_steps: 0,
            reset_min_steps: 0,
            reset_check: false,
            reset_check_grace_steps: 0,
            reset_check_in_reset_region: true,
            reset_check_by: ResetCheckBy::Both,
            reset_refusal: ResetRefusal::HardReset,
            reset_refusal_record: AbortRecord::Nothing,
            reset_fall_margin: None,
            fall_check: false,
            fall_q_min: default_fall_q_min(),
            reset_fall_q_min: None,
            fall_rule: None,
            fall_arming: FallArming::Always,
            fall_critics: default_fall_critics(),
            fall_gamma: None,
            fall_backup_draws: None,
            fall_updates: None,
            fall_backup: FallBackup::FallAgent,
            reset_actor_fall_weight: None,
            reset_actor_fall_hinge: false,
        }
    }
}

/// A configuration value that cannot work, named.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ConfigError(pub String);

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ConfigError {}

impl LntConfig {
    /// Checks every field, naming the first one that cannot work.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let err = |m: String| Err(ConfigError(m));
        if self.forward_steps == 0 {
            return err("forward_steps (T_f) must be at least 1".into());
        }
        if self.reset_steps == 0 {
            return err("reset_steps (T_r) must be at least 1".into());
        }
        if self.reset_attempts == 0 {
            return err("reset_attempts (N) must be at least 1".into());
        }
        if self.reset_min_steps > self.reset_steps {
            return err(format!(
                "reset_min_steps {} exceeds reset_steps (T_r) {}",
                self.reset_min_steps, self.reset_steps
            ));
        }
        if !self.q_min.is_finite() {
            return err(format!("q_min must be a finite number, got {}", self.q_min));
        }
        // Reset rewards lie in [0, 1]: at r_min ≥ 1 no state is in S_reset = {r_r > r_min}, below
        // 0 every state is, and either way no reset attempt means anything.
        if !(0.0..1.0).contains(&self.reset_reward_min) {
            return err(format!(
                "reset_reward_min (r_min) must lie in [0, 1) (reset rewards lie in [0, 1], and \
                 S_reset = {{r_r > r_min}}), got {}",
                self.reset_reward_min
            ));
        }
        if !(self.fall_q_min > -1.0 && self.fall_q_min < 0.0) {
            return err(format!(
                "fall_q_min must lie between -1 and 0 (the fall critics' values), got {}",
                self.fall_q_min
            ));
        }
        if self.fall_critics == 0 {
            return err("fall_critics must be at least 1".into());
        }
        self.validate_checks()
    }
}

#[cfg(test)]
#[path = "config_tests.rs"]
mod tests;
