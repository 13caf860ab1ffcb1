//! What the reset agent's options take from the task: the potential `reset.potential_shaping`
//! shapes its reward with, and the reset target `reset.goal_relabel` conditions it on.

use super::TrainConfig;
use lnt_envs::rewards::{ResetGoal, ResetPotential};
use lnt_envs::task::{Task, TaskError};

impl TrainConfig {
    /// The potential `Φ` that `reset.potential_shaping` shapes the reset reward with: `None`
    /// without shaping, an error when the task `env` has none.
    pub fn reset_shaping_potential(&self, env: &dyn Task) -> Result<Option<ResetPotential>, TaskError> {
        if self.reset.potential_shaping == 0.0 {
            return Ok(None);
        }
        env.reset_potential().map(Some).ok_or_else(|| {
            TaskError::BadConfig(format!(
                "reset agent: potential_shaping needs a reset potential, and the task {} has none (the cliff tasks and pusher have one)",
                self.run.env
            ))
        })
    }

    /// What the reset critics leave out of `Q` in each state, `w·Φ(s)` with
    /// `reset.potential_shaping` w, for the ensembles that read them; `None` without shaping.
    pub fn reset_value_offset(&self) -> Result<Option<lnt_nn::ValueOffset>, TaskError> {
        if self.reset.potential_shaping == 0.0 {
            return Ok(None);
        }
        let Some(potential) = self.reset_shaping_potential(self.make_env()?.as_ref())? else {
            return Ok(None);
        };
        let agent = self.reset.clone();
        Ok(Some(lnt_nn::ValueOffset::new(move |obs: &[f32]| {
            agent.value_offset(potential.value(obs))
        })))
    }

    /// The reset target `reset.goal_relabel` conditions the reset agent on: `None` without
    /// relabeling; an error when the task `env` has none, on the forward agent, or beside the
    /// options that read the observation as the task gives it (`normalize_obs`, whose statistics
    /// are of the observation alone, and `potential_shaping`, whose potential measures the
    /// distance to the start).
    pub fn reset_goal(&self, env: &dyn Task) -> Result<Option<ResetGoal>, TaskError> {
        let bad = |e: String| Err(TaskError::BadConfig(e));
        if self.forward.goal_relabel != 0.0 {
            return bad("forward agent: goal_relabel must be 0 (it conditions the reset agent on its reset target; the forward task has one goal)".into());
        }
        if self.reset.goal_relabel == 0.0 {
            return Ok(None);
        }
        if self.reset.normalize_obs {
            return bad("reset agent: goal_relabel and normalize_obs cannot be combined (the statistics are of the task's observation, without the target)".into());
        }
        if self.reset.potential_shaping != 0.0 {
            return bad("reset agent: goal_relabel and potential_shaping cannot be combined (the potential measures the distance to the start, not to a relabeled target)".into());
        }
        match env.reset_goal() {
            Some(goal) => Ok(Some(goal)),
            None => bad(format!(
                "reset agent: goal_relabel needs a reset target, and the task {} has none (pusher has one)",
                self.run.env
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::train_config::{Overrides, Preset, TrainConfig};

    fn config(env: &str, sets: &[&str]) -> Result<TrainConfig, String> {
        let o = Overrides {
            env: Some(env.into()),
            ..Overrides::default()
        };
        let c = TrainConfig::resolve(Preset::Quick, &o, "t").map_err(|e| e.0)?;
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        c.with_settings(&sets).map_err(|e| e.0)
    }

    #[test]
    fn a_goal_conditioned_reset_agent_needs_a_task_with_a_reset_target() {
        let c = config("pusher", &["reset.goal_relabel=0.5"]).unwrap();
        let goal = c.reset_goal(c.make_env().unwrap().as_ref()).unwrap().unwrap();
        assert_eq!(goal.dims, [8, 9]);
        let plain = config("pusher", &[]).unwrap();
        assert!(
            plain
                .reset_goal(plain.make_env().unwrap().as_ref())
                .unwrap()
                .is_none()
        );
        let e = config("cliff_walker", &["reset.goal_relabel=0.5"]).unwrap_err();
        assert!(e.contains("goal_relabel") && e.contains("cliff_walker"), "{e}");
        let e = config("pusher", &["forward.goal_relabel=0.5"]).unwrap_err();
        assert!(e.contains("forward agent: goal_relabel"), "{e}");
        for other in ["reset.normalize_obs=true", "reset.potential_shaping=10"] {
            let e = config("pusher", &["reset.goal_relabel=0.5", other]).unwrap_err();
            assert!(e.contains("cannot be combined"), "{other}: {e}");
        }
    }
}
