//! Tabular Q-learning agents for the gridworld: each agent is an ensemble of Q-tables with
//! different random initializations (paper App. F.1), acting ε-greedily on the ensemble maximum
//! (or mean, [`ActBy`]; the gridworld study's default is the maximum) and learning online from
//! every transition.

use lnt_controller::{Event, Phase, Policies, Tick};
use lnt_seeding::Rng;
use rand::Rng as _;

/// An ensemble of Q-tables over `states × actions`, member-major.
#[derive(Clone, Debug)]
pub struct QEnsemble {
    states: usize,
    actions: usize,
    members: usize,
    q: Vec<f32>,
}

impl QEnsemble {
    /// `members` tables, every entry drawn from U(init.0, init.1).
    pub fn new(states: usize, actions: usize, members: usize, init: (f32, f32), rng: &mut Rng) -> Self {
        let (lo, hi) = init;
        let q = (0..states * actions * members)
            .map(|_| lo + (hi - lo) * rng.random::<f32>())
            .collect();
        QEnsemble {
            states,
            actions,
            members,
            q,
        }
    }

    /// The number of tables.
    pub fn members(&self) -> usize {
        self.members
    }

    fn index(&self, member: usize, s: usize, a: usize) -> usize {
        (member * self.states + s) * self.actions + a
    }

    /// `Q_member(s, a)`.
    pub fn value(&self, member: usize, s: usize, a: usize) -> f32 {
        self.q[self.index(member, s, a)]
    }

    /// Appends every member's `Q(s, a)` to `out`.
    pub fn values(&self, s: usize, a: usize, out: &mut Vec<f32>) {
        out.extend((0..self.members).map(|m| self.value(m, s, a)));
    }

    /// The ensemble mean of `Q(s, a)`.
    pub fn mean(&self, s: usize, a: usize) -> f32 {
        (0..self.members).map(|m| self.value(m, s, a)).sum::<f32>() / self.members as f32
    }

    /// The ensemble maximum of `Q(s, a)`.
    pub fn max(&self, s: usize, a: usize) -> f32 {
        (0..self.members)
            .map(|m| self.value(m, s, a))
            .fold(f32::NEG_INFINITY, f32::max)
    }

    /// How the ensemble scores `(s, a)` when it acts.
    pub fn score(&self, s: usize, a: usize, by: ActBy) -> f32 {
        match by {
            ActBy::Mean => self.mean(s, a),
            ActBy::Max => self.max(s, a),
        }
    }

    /// The action of highest score in `s`, ties broken uniformly at random.
    pub fn greedy(&self, s: usize, by: ActBy, rng: &mut Rng) -> usize {
        let mut best = f32::NEG_INFINITY;
        let mut ties = 0u32;
        let mut choice = 0;
        for a in 0..self.actions {
            let v = self.score(s, a, by);
            if v > best {
                best = v;
                ties = 1;
                choice = a;
            } else if v == best {
                // Reservoir choice among equal values: each tie kept with probability 1/ties.
                ties += 1;
                if rng.random_range(0..ties) == 0 {
                    choice = a;
                }
            }
        }
        choice
    }

    /// ε-greedy: a uniform action with probability `epsilon`, else [`QEnsemble::greedy`].
    pub fn epsilon_greedy(&self, s: usize, by: ActBy, epsilon: f32, rng: &mut Rng) -> usize {
        if rng.random::<f32>() < epsilon {
            rng.random_range(0..self.actions)
        } else {
            self.greedy(s, by, rng)
        }
    }

    /// One Q-learning step on every member, each bootstrapping from its own table:
    /// `Q_m(s, a) += lr · (r + γ · max_a' Q_m(s', a') − Q_m(s, a))`, where `next = None` (a
    /// terminal) drops the bootstrap term.
    pub fn update(&mut self, s: usize, a: usize, r: f32, next: Option<usize>, gamma: f32, lr: f32) {
        for m in 0..self.members {
            let bootstrap = next.map_or(0.0, |n| {
                (0..self.actions)
                    .map(|b| self.value(m, n, b))
                    .fold(f32::NEG_INFINITY, f32::max)
            });
            let i = self.index(m, s, a);
            self.q[i] += lr * (r + gamma * bootstrap - self.q[i]);
        }
    }
}

/// How an ensemble scores actions when it acts (greedily, or in the greedy part of ε-greedy).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ActBy {
    /// The ensemble mean.
    Mean,
    /// The ensemble maximum: optimism in the face of uncertainty, the upper end of the ensemble's
    /// spread (as in the UCB exploration over Q-ensembles of Chen et al. 2017, which the paper cites
    /// in §4.4). In an absorbing cell this makes the reset agent try the action some member still
    /// rates highest, so every member learns quickly that nothing leads out.
    Max,
}

impl std::str::FromStr for ActBy {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "mean" => Ok(ActBy::Mean),
            "max" => Ok(ActBy::Max),
            _ => Err(format!(
                "unknown ensemble action rule '{s}' (expected mean or max)"
            )),
        }
    }
}

/// The learning settings of both tabular agents.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TabularParams {
    /// Discount γ.
    pub gamma: f32,
    /// Learning rate (1.0 suits the deterministic gridworld).
    pub lr: f32,
    /// ε of the forward policy.
    pub eps_forward: f32,
    /// ε of the reset policy.
    pub eps_reset: f32,
    /// Tables per ensemble.
    pub ensemble: usize,
    /// How both ensembles score actions when they act.
    pub act_by: ActBy,
    /// The forward tables' initial values are drawn from U(lo, hi).
    pub forward_init: (f32, f32),
    /// The reset tables' initial values are drawn from U(lo, hi).
    pub reset_init: (f32, f32),
    /// Both agents learn from every transition with their own reward; if false, each learns only
    /// from its own phase's transitions.
    pub shared_experience: bool,
}

/// The forward and reset agents of one gridworld run, as the controller's [`Policies`].
pub struct TabularAgents {
    /// The forward agent's ensemble.
    pub forward: QEnsemble,
    /// The reset agent's ensemble; its values decide aborts.
    pub reset: QEnsemble,
    params: TabularParams,
    rng: Rng,
}

impl TabularAgents {
    /// Both agents, initialized from `rng`, which then drives their exploration.
    pub fn new(states: usize, actions: usize, params: TabularParams, mut rng: Rng) -> Self {
        let forward = QEnsemble::new(states, actions, params.ensemble, params.forward_init, &mut rng);
        let reset = QEnsemble::new(states, actions, params.ensemble, params.reset_init, &mut rng);
        TabularAgents {
            forward,
            reset,
            params,
            rng,
        }
    }

    /// The learning settings.
    pub fn params(&self) -> &TabularParams {
        &self.params
    }

    /// Learns from one tick of the controller. An executed step teaches both agents (with shared
    /// experience), each with its own reward: the forward agent stops bootstrapping where the task
    /// terminated, the reset agent where it reached `S_reset`. A refused action teaches only the
    /// agent of its phase, and only if the controller says so, as a zero-reward terminal.
    pub fn learn(&mut self, tick: &Tick<usize, usize>) {
        let p = &self.params;
        match &tick.event {
            Event::Executed(t) => {
                let shared = p.shared_experience;
                let next = |end: bool| (!end).then_some(t.next_obs);
                if shared || t.phase == Phase::Forward {
                    let (r, next) = (t.reward_forward, next(t.terminated));
                    self.forward.update(t.obs, t.action, r, next, p.gamma, p.lr);
                }
                if shared || t.phase == Phase::Reset {
                    let (r, next) = (t.reward_reset, next(t.in_reset_region));
                    self.reset.update(t.obs, t.action, r, next, p.gamma, p.lr);
                }
            }
            Event::Aborted(a) if a.teach => {
                let agent = match tick.phase {
                    Phase::Forward => &mut self.forward,
                    Phase::Reset => &mut self.reset,
                };
                agent.update(a.obs, a.action, 0.0, None, p.gamma, p.lr)
            }
            Event::Aborted(_) => {}
        }
    }
}

impl Policies<usize, usize> for TabularAgents {
    fn forward_action(&mut self, obs: &usize) -> usize {
        self.forward
            .epsilon_greedy(*obs, self.params.act_by, self.params.eps_forward, &mut self.rng)
    }

    fn reset_action(&mut self, obs: &usize) -> usize {
        self.reset
            .epsilon_greedy(*obs, self.params.act_by, self.params.eps_reset, &mut self.rng)
    }

    fn reset_q_values(&mut self, obs: &usize, action: &usize, out: &mut Vec<f32>) {
        self.reset.values(*obs, *action, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lnt_seeding as seeding;

    #[test]
    fn init_is_within_bounds_and_members_differ() {
        let mut rng = seeding::rng(0, &["t"], 0);
        let q = QEnsemble::new(3, 4, 5, (0.0, 0.1), &mut rng);
        assert!(q.q.iter().all(|v| (0.0..0.1).contains(v)));
        assert_ne!(q.value(0, 0, 0), q.value(1, 0, 0));
    }

    #[test]
    fn update_is_q_learning_per_member() {
        let mut rng = seeding::rng(0, &["t"], 0);
        let mut q = QEnsemble::new(2, 2, 2, (0.0, 1.0), &mut rng);
        let max1: Vec<f32> = (0..2).map(|m| q.value(m, 1, 0).max(q.value(m, 1, 1))).collect();
        q.update(0, 1, 0.5, Some(1), 0.9, 1.0);
        for (m, max) in max1.iter().enumerate() {
            assert!((q.value(m, 0, 1) - (0.5 + 0.9 * max)).abs() < 1e-6);
        }
        let before = q.value(0, 0, 0);
        q.update(0, 0, 1.0, None, 0.9, 0.5);
        assert!((q.value(0, 0, 0) - (before + 0.5 * (1.0 - before))).abs() < 1e-6);
        q.update(1, 1, 0.0, None, 0.9, 1.0);
        assert_eq!((q.value(0, 1, 1), q.value(1, 1, 1)), (0.0, 0.0));
    }

    #[test]
    fn greedy_breaks_ties_at_random_and_prefers_the_best() {
        let mut rng = seeding::rng(0, &["t"], 0);
        let mut q = QEnsemble::new(1, 4, 1, (0.0, 0.0), &mut rng);
        let mut seen = [0; 4];
        for _ in 0..400 {
            seen[q.greedy(0, ActBy::Mean, &mut rng)] += 1;
        }
        assert!(
            seen.iter().all(|&n| n > 50),
            "ties spread over all actions: {seen:?}"
        );
        q.update(0, 2, 1.0, None, 0.9, 1.0);
        assert!((0..50).all(|_| q.greedy(0, ActBy::Mean, &mut rng) == 2));
        assert!((0..50).any(|_| q.epsilon_greedy(0, ActBy::Mean, 1.0, &mut rng) != 2));
    }

    #[test]
    fn acting_by_max_follows_the_most_optimistic_member() {
        let mut rng = seeding::rng(0, &["t"], 0);
        let mut q = QEnsemble::new(1, 2, 2, (0.0, 0.0), &mut rng);
        // Member 0 rates action 0 at 0.9; both members rate action 1 at 0.5.
        q.q = vec![0.9, 0.5, 0.0, 0.5];
        assert_eq!(q.greedy(0, ActBy::Max, &mut rng), 0);
        assert_eq!(q.greedy(0, ActBy::Mean, &mut rng), 1);
        assert_eq!(q.score(0, 0, ActBy::Max), 0.9);
    }
}
