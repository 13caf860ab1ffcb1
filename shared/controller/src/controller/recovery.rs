//! What follows a reset action the check refuses (`reset_refusal`): a hard reset, the fall
//! agent's action in its place, or the first of a set of drawn actions the fall critics approve;
//! and whether the fall critics see a safer action than a refused one (`reset_fall_margin`).

use super::{Controller, Phase, Policies};
use crate::config::{AbortRecord, ResetRefusal};
use crate::tick::{AbortEvent, Event, HardResetCause, Tick};
use lnt_envs::env::Env;

impl<E: Env> Controller<E> {
    /// The action that takes the refused reset action `refused`'s place under `reset_refusal`,
    /// if any: the fall agent's (under `checked-fall-policy` only if the fall critics approve
    /// it), or under `resampled` the first of the policies' alternatives the fall critics
    /// approve, else the one they value highest (under `checked-resampled` none).
    pub(super) fn recovery<P: Policies<E::Obs, E::Action>>(
        &mut self,
        policies: &mut P,
        refused: &E::Action,
    ) -> Option<E::Action> {
        let checked = match self.config.reset_refusal {
            ResetRefusal::HardReset | ResetRefusal::FailedAttempt => return None,
            ResetRefusal::FallPolicy => false,
            ResetRefusal::CheckedFallPolicy => true,
            ResetRefusal::Resampled => return self.safest_alternative(policies, refused, true),
            ResetRefusal::CheckedResampled => {
                return self.safest_alternative(policies, refused, false);
            }
        };
        let action = policies.fall_action(&self.obs)?;
        (!checked || self.fall_verdict(policies, &action).0).then_some(action)
    }

    /// The first of the policies' alternatives to `refused` that the fall critics approve, else
    /// (with `or_safest`) the one whose folded fall value is highest; `None` if there are none
    /// (or every value is NaN).
    fn safest_alternative<P: Policies<E::Obs, E::Action>>(
        &mut self,
        policies: &mut P,
        refused: &E::Action,
        or_safest: bool,
    ) -> Option<E::Action> {
        let mut candidates = Vec::new();
        policies.alternative_actions(refused, &mut candidates);
        let mut best: Option<(f32, usize)> = None;
        for i in 0..candidates.len() {
            let (approved, value) = self.fall_verdict(policies, &candidates[i]);
            if approved {
                return Some(candidates.swap_remove(i));
            }
            if !value.is_nan() && best.is_none_or(|(v, _)| value > v) {
                best = Some((value, i));
            }
        }
        best.filter(|_| or_safest).map(|(_, i)| candidates.swap_remove(i))
    }

    /// Whether the fall critics value some action more than `margin` above `action` (folded fall
    /// value `value`) in the current state: the fall agent's own, or one of the policies'
    /// alternatives to `action` (`reset_fall_margin`). With neither to compare, or a NaN value,
    /// the refusal stands.
    pub(super) fn safer_action_seen<P: Policies<E::Obs, E::Action>>(
        &mut self,
        policies: &mut P,
        action: &E::Action,
        value: f32,
        margin: f32,
    ) -> bool {
        let mut candidates = Vec::new();
        policies.alternative_actions(action, &mut candidates);
        candidates.extend(policies.fall_action(&self.obs));
        if value.is_nan() || candidates.is_empty() {
            return true;
        }
        candidates
            .iter()
            .any(|c| self.fall_verdict(policies, c).1 > value + margin)
    }

    /// Ends the attempt on a refused reset action `action` (folded value `q`): in a hard reset,
    /// or under `failed-attempt` as a failed attempt (a hard reset only at the N-th in a row).
    pub(super) fn refuse_reset_action(&mut self, action: E::Action, q: f32) -> Tick<E::Obs, E::Action> {
        let event = Event::Aborted(AbortEvent {
            obs: self.obs.clone(),
            action,
            q,
            teach: self.config.reset_refusal_record == AbortRecord::ZeroTerminal,
        });
        let mut tick = self.tick(Phase::Reset, event);
        if self.config.reset_refusal == ResetRefusal::FailedAttempt {
            self.reset_failed(&mut tick);
            return tick;
        }
        self.counters.count_failure();
        tick.reset_end = Some(false);
        self.hard_reset(HardResetCause::ResetRefused, &mut tick);
        tick
    }

    /// Whether the fall critics' folded value of `action` in the current state is at least
    /// `fall_q_min` (in a reset attempt `reset_fall_q_min` if set), folded by `fall_rule` (an
    /// empty ensemble approves), and that value.
    pub(super) fn fall_verdict<P: Policies<E::Obs, E::Action>>(
        &mut self,
        policies: &mut P,
        action: &E::Action,
    ) -> (bool, f32) {
        let threshold = match self.phase {
            Phase::Forward => self.config.fall_q_min,
            Phase::Reset => self.config.reset_fall_threshold(),
        };
        self.q_buf.clear();
        policies.fall_q_values(&self.obs, action, threshold, &mut self.q_buf);
        let rule = self.config.fall_rule.unwrap_or(self.config.abort_rule);
        rule.approves(&self.q_buf, threshold)
    }
}
