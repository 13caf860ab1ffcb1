//! One gridworld run: tabular LNT on one seed with one abort rule and `Q_min`, until solved or a
//! cap.
//!
//! **Solved** means the greedy forward policy, run from the start with the abort check on (the
//! policy as it would be deployed), reaches a goal in `solve_streak` consecutive checks, one check
//! after each forward episode, counting only once training has earned a goal reward (so a lucky
//! untrained greedy path, or a first visit to an absorbing goal, does not count).

use crate::tabular::{TabularAgents, TabularParams};
use lnt_controller::{AbortRule, Controller, Event, LntConfig, Mode};
use lnt_envs::env::Env;
use lnt_envs::grid_layout::{Cell, GridLayout};
use lnt_envs::gridworld::Gridworld;
use lnt_seeding::{self as seeding, Rng};
use serde::{Deserialize, Serialize};

/// The resolved configuration of a study: what it sweeps and everything each run shares.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudyConfig {
    /// The abort rules swept, in order.
    pub abort_rules: Vec<AbortRule>,
    /// The `Q_min` values swept, ascending.
    pub q_mins: Vec<f32>,
    /// Seeds per (abort rule, `Q_min`).
    pub seeds: u64,
    /// The controller's settings; each run replaces `abort_rule` and `q_min` by its own.
    pub lnt: LntConfig,
    /// The tabular agents' settings.
    pub agents: TabularParams,
    /// Consecutive successful greedy checks that make a run solved.
    pub solve_streak: u32,
    /// A run stops unsolved after this many env steps (forward and reset).
    pub max_env_steps: u64,
    /// A run stops unsolved after this many forward decisions, aborted ones included.
    pub max_decisions: u64,
    /// The root of every random stream.
    pub root_seed: u64,
}

/// Which goal a greedy forward policy reaches.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GoalReached {
    /// A goal that can be left (`G`).
    Reversible,
    /// The absorbing goal (`A`).
    Absorbing,
    /// No goal within `T_f` steps, or an abort on the way.
    None,
}

/// The outcome of one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeedResult {
    /// The seed index (the same index gives the same initial tables under every rule and `Q_min`).
    pub seed: u64,
    /// Hard resets until solved (or until the cap).
    pub hard_resets: u64,
    /// Env steps (forward and reset) until solved; `None` if never solved.
    pub steps_to_solve: Option<u64>,
    /// Early aborts until solved (or the cap).
    pub early_aborts: u64,
    /// Whether the run was solved before the cap.
    pub solved: bool,
    /// Which goal the final greedy policy (abort check on) reaches.
    pub goal_reached: GoalReached,
    /// Env steps taken in all.
    pub env_steps: u64,
    /// Forward decisions taken in all.
    pub forward_decisions: u64,
    /// Entries into absorbing cells (ground truth).
    pub irreversible_entries: u64,
    /// Hard resets the episodic learner would have needed for the same forward experience.
    pub status_quo_hard_resets: u64,
    /// Reset attempts that reached the start.
    pub reset_success_rate: f64,
    /// Early aborts per cell (row-major, as the layout).
    pub abort_counts: Vec<u32>,
}

/// The settings of one run within a study.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunKey {
    /// How the reset ensemble's values fold.
    pub abort_rule: AbortRule,
    /// The abort threshold.
    pub q_min: f32,
    /// The seed index.
    pub seed: u64,
}

/// Runs the greedy forward policy from the start for up to `T_f` steps, with the abort check on in
/// [`Mode::Lnt`], and tells which goal it reaches.
fn greedy_check(
    env: &mut Gridworld,
    agents: &TabularAgents,
    lnt: &LntConfig,
    rng: &mut Rng,
    q: &mut Vec<f32>,
) -> GoalReached {
    let mut s = env.reset(None).obs;
    for _ in 0..lnt.forward_steps {
        let a = agents.forward.greedy(s, agents.params().act_by, rng);
        if lnt.mode == Mode::Lnt {
            q.clear();
            agents.reset.values(s, a, q);
            if !lnt.abort_rule.approves(q, lnt.q_min).0 {
                return GoalReached::None;
            }
        }
        let step = env.step(&a);
        s = step.obs;
        match env.layout().cells[s] {
            Cell::Goal => return GoalReached::Reversible,
            Cell::AbsorbingGoal => return GoalReached::Absorbing,
            _ => {}
        }
    }
    GoalReached::None
}

/// Runs one seed to the end.
pub fn run(layout: &GridLayout, config: &StudyConfig, key: RunKey) -> SeedResult {
    let root = config.root_seed;
    let lnt = LntConfig {
        abort_rule: key.abort_rule,
        q_min: key.q_min,
        ..config.lnt.clone()
    };
    let env = Gridworld::new(layout.clone());
    let states = layout.cells.len();
    let actions = env.action_space().size();
    let env_seed = seeding::derive(root, &["gridworld", "env"], key.seed);
    let mut controller = Controller::new(lnt.clone(), env, env_seed).expect("the study validates its config");
    let agents_rng = seeding::rng(root, &["gridworld", "agents"], key.seed);
    let mut agents = TabularAgents::new(states, actions, config.agents.clone(), agents_rng);
    let mut check_rng = seeding::rng(root, &["gridworld", "check"], key.seed);
    let mut check_env = Gridworld::new(layout.clone());
    let mut q = Vec::with_capacity(config.agents.ensemble);

    let mut abort_counts = vec![0u32; states];
    let mut earned_goal = false;
    let mut streak = 0;
    let mut solved_at = None;
    loop {
        let n = controller.counters();
        if n.env_steps() >= config.max_env_steps || n.forward_decisions >= config.max_decisions {
            break;
        }
        let tick = controller.step(&mut agents);
        match &tick.event {
            Event::Aborted(a) => abort_counts[a.obs] += 1,
            Event::Executed(t) => earned_goal |= t.reward_forward > 0.0,
        }
        agents.learn(&tick);
        if tick.forward_end.is_some() {
            let reached = greedy_check(&mut check_env, &agents, &lnt, &mut check_rng, &mut q);
            streak = if earned_goal && reached != GoalReached::None {
                streak + 1
            } else {
                0
            };
            if streak >= config.solve_streak {
                solved_at = Some(*controller.counters());
                break;
            }
        }
    }
    let end = solved_at.unwrap_or(*controller.counters());
    SeedResult {
        seed: key.seed,
        hard_resets: end.hard_resets,
        steps_to_solve: solved_at.map(|c| c.env_steps()),
        early_aborts: end.early_aborts,
        solved: solved_at.is_some(),
        goal_reached: greedy_check(&mut check_env, &agents, &lnt, &mut check_rng, &mut q),
        env_steps: end.env_steps(),
        forward_decisions: end.forward_decisions,
        irreversible_entries: end.irreversible_entries,
        status_quo_hard_resets: end.status_quo_hard_resets,
        reset_success_rate: end.reset_success_rate(),
        abort_counts,
    }
}
