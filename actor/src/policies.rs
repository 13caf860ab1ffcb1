//! The policies an actor runs, built from the learner's latest snapshot: the forward policy and
//! the reset policy (each with its exploration noise) and the reset agent's Q-ensemble, which
//! approves every forward action.

use lnt_shared::lnt::{AbortRule, Policies};
use lnt_shared::nn::noise::ExplorationNoise;
use lnt_shared::nn::snapshot::SnapshotLayout;
use lnt_shared::nn::{PolicyNet, QEnsemble};

/// The networks of one snapshot and the actor's noise processes.
pub struct SnapshotPolicies {
    layout: SnapshotLayout,
    forward: PolicyNet,
    reset: PolicyNet,
    ensemble: QEnsemble,
    forward_noise: ExplorationNoise,
    reset_noise: ExplorationNoise,
    rule: AbortRule,
    q_min: f32,
    version: u64,
    checks: u64,
    recomputed: u64,
}

impl SnapshotPolicies {
    /// The policies of `snapshot` (version `version`), exploring with the given noise processes;
    /// abort checks fold by `rule` against `q_min`.
    pub fn new(
        layout: SnapshotLayout,
        snapshot: &[f32],
        version: u64,
        noise: (ExplorationNoise, ExplorationNoise),
        rule: AbortRule,
        q_min: f32,
    ) -> Self {
        let reset_arena = layout.reset_arena(snapshot);
        SnapshotPolicies {
            forward: PolicyNet::new(&layout.forward, layout.forward_actor(snapshot)),
            reset: PolicyNet::new(&layout.reset, reset_arena),
            ensemble: QEnsemble::new(&layout.reset, reset_arena),
            layout,
            forward_noise: noise.0,
            reset_noise: noise.1,
            rule,
            q_min,
            version,
            checks: 0,
            recomputed: 0,
        }
    }

    /// Takes the networks of a newer snapshot; the noise processes go on.
    pub fn load(&mut self, snapshot: &[f32], version: u64) {
        let l = self.layout;
        self.forward = PolicyNet::new(&l.forward, l.forward_actor(snapshot));
        self.reset = PolicyNet::new(&l.reset, l.reset_arena(snapshot));
        self.ensemble = QEnsemble::new(&l.reset, l.reset_arena(snapshot));
        self.version = version;
    }

    /// The snapshot version the policies come from.
    pub fn version(&self) -> u64 {
        self.version
    }

    /// Starts new episodes of both noise processes.
    pub fn reset_noise(&mut self) {
        self.forward_noise.reset();
        self.reset_noise.reset();
    }

    /// Abort checks so far, and how many of them needed the f32 networks.
    pub fn checks(&self) -> (u64, u64) {
        (self.checks, self.recomputed)
    }
}

impl Policies<Vec<f32>, Vec<f32>> for SnapshotPolicies {
    fn forward_action(&mut self, obs: &Vec<f32>) -> Vec<f32> {
        let mut a = vec![0.0; self.layout.forward.dims.act];
        self.forward.act(obs, &mut a);
        self.forward_noise.perturb(&mut a);
        a
    }

    fn reset_action(&mut self, obs: &Vec<f32>) -> Vec<f32> {
        let mut a = vec![0.0; self.layout.reset.dims.act];
        self.reset.act(obs, &mut a);
        self.reset_noise.perturb(&mut a);
        a
    }

    fn reset_q_values(&mut self, obs: &Vec<f32>, action: &Vec<f32>, out: &mut Vec<f32>) {
        let check = self
            .ensemble
            .q_values_for_abort(obs, action, self.rule, self.q_min, out);
        self.checks += 1;
        self.recomputed += u64::from(check.recomputed);
    }
}
