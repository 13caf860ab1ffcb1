//! The learner of a training run: the shared replay, both DDPG agents, and the ports to the
//! actors. [`Learner::poll`] is one iteration: answer hard-reset requests, take the transitions
//! that arrived, do the updates they paid for, publish a snapshot when due, and tell the actors
//! how far they may go. The same learner runs in its process and, with the actors stepped
//! beside it, in an in-process run.
//!
//! Updates are paid for by data: every transition credits `updates_per_step` updates to each
//! agent that learns from it (both agents with `cadence = both`; only the acting phase's agent
//! with `active`); none before the replay holds `warmup_steps` entries. Actors may run at most
//! `step_slack` decisions ahead of the updates owed, which holds the update-to-data ratio however
//! fast the envs are.

use crate::ddpg::{Ddpg, Minibatch, UpdateStats};
use crate::operator::{Operator, OperatorMode};
use crate::replay::Replay;
use iceoryx2::node::Node;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::service::Service;
use lnt_controller::{Counters, Mode, Phase};
use lnt_envs::task;
use lnt_nn::QEnsemble;
use lnt_nn::snapshot::SnapshotLayout;
use lnt_seeding::{self as seeding, Rng};
use lnt_shared::ddpg_config::LrDecay;
use lnt_shared::ipc::messages::{RunControl, SnapshotHeader, TransitionBatch};
use lnt_shared::ipc::{RunName, services};
use lnt_shared::train_config::{Cadence, TrainConfig};

/// What the learner knows of one actor rank, over all the processes it has had.
#[derive(Clone, Copy, Debug, Default)]
pub struct ActorView {
    /// The counters of its current process, from its latest batch.
    pub counters: Counters,
    /// The counters of its earlier processes (it was restarted), summed.
    pub retired: Counters,
    /// Which process of the rank sent the latest batch.
    pub incarnation: Option<u32>,
    /// The sequence number of its latest batch.
    pub last_seq: Option<u64>,
    /// Batches lost between the ones received (a lagging learner drops the oldest).
    pub dropped: u64,
    /// Processes of the rank seen.
    pub processes: u32,
    /// Seconds its current process spent in IPC, of `busy_s`.
    pub ipc_s: f64,
    /// Seconds its current process has run.
    pub busy_s: f64,
}

impl ActorView {
    /// Its counters over all its processes.
    pub fn total(&self) -> Counters {
        let mut c = self.retired;
        c.add(&self.counters);
        c
    }

    /// Decisions of its current process: env steps and early aborts (what its allowance counts).
    pub fn work(&self) -> u64 {
        self.counters.decisions()
    }

    /// Whether it has used up its share of the budget: `share` env steps, or (an actor whose
    /// actions are all refused) the most decisions they allow.
    pub fn finished(&self, share: u64) -> bool {
        let t = self.total();
        t.env_steps() >= share || t.decisions() >= share.saturating_mul(RunControl::MAX_DECISIONS_PER_STEP)
    }

    fn take(&mut self, batch: &TransitionBatch) {
        if self.incarnation != Some(batch.incarnation) {
            if self.incarnation.is_some() {
                self.retired.add(&self.counters);
            }
            self.incarnation = Some(batch.incarnation);
            self.processes += 1;
            self.last_seq = None;
        }
        if let Some(last) = self.last_seq
            && batch.seq > last + 1
        {
            self.dropped += batch.seq - last - 1;
        }
        self.last_seq = Some(batch.seq);
        self.counters = Counters::from(&batch.counters);
        (self.ipc_s, self.busy_s) = (batch.ipc_seconds, batch.busy_seconds);
    }
}

/// One agent with its minibatches and the updates it is owed.
struct Trainee {
    agent: Ddpg,
    batches: Vec<Minibatch>,
    owed: f64,
    learns: bool,
    last: Option<UpdateStats>,
}

impl Trainee {
    fn new(agent: Ddpg, obs: usize, act: usize, learns: bool) -> Self {
        let c = agent.config();
        let batches = (0..c.minibatches())
            .map(|_| Minibatch::new(c.batch_size, obs, act))
            .collect();
        Trainee {
            agent,
            batches,
            owed: 0.0,
            learns,
            last: None,
        }
    }

    fn ready(&self, replay: &Replay, phase: Phase) -> bool {
        let eligible = match phase {
            Phase::Forward => replay.len(),
            Phase::Reset => replay.len() - replay.aborts(),
        };
        let c = self.agent.config();
        self.learns && eligible >= c.warmup_steps.max(c.batch_size)
    }
}

/// The learner's side of a run.
pub struct Learner<S: Service> {
    config: TrainConfig,
    layout: SnapshotLayout,
    replay: Replay,
    forward: Trainee,
    reset: Trainee,
    rng: Rng,
    transitions: Subscriber<S, TransitionBatch, ()>,
    snapshot: Publisher<S, [f32], SnapshotHeader>,
    control: Publisher<S, RunControl, ()>,
    operator: Option<Operator<S>>,
    actors: Vec<ActorView>,
    snapshot_buf: Vec<f32>,
    version: u64,
    since_snapshot: u64,
    generation: u64,
    last_control: RunControl,
    stopping: bool,
    records: u64,
    refused: u64,
    lag_sum: f64,
    lag_n: u64,
}

/// Updates one poll may do before it looks at the actors again.
const UPDATES_PER_POLL: usize = 4;

impl<S: Service> Learner<S> {
    /// The learner of the run `config` describes; it publishes the first snapshot (the fresh
    /// networks) at once. With `operator`, it serves the run's hard resets.
    pub fn new(node: &Node<S>, config: &TrainConfig, operator: Option<OperatorMode>) -> Result<Self, String> {
        let run = RunName::new(&config.run.name).map_err(|e| e.0)?;
        let limits = config.limits();
        let probe = task::make(&config.run.env, &config.task).map_err(|e| e.to_string())?;
        let (obs, act) = (probe.observation_space().size(), probe.action_space().size());
        let layout = config.snapshot_layout(obs, act);
        let root = config.run.seed;
        let forward = Ddpg::new(
            &config.forward,
            obs,
            act,
            seeding::derive(root, &["learner", "forward"], 0),
        )?;
        let reset = Ddpg::new(
            &config.reset,
            obs,
            act,
            seeding::derive(root, &["learner", "reset"], 0),
        )?;
        let capacity = config.forward.replay_capacity.max(config.reset.replay_capacity);
        let replay = Replay::new(obs, act, capacity).map_err(|e| e.0)?;
        let lnt = config.lnt.mode == Mode::Lnt;
        let operator = match operator {
            Some(mode) => {
                let factory = services::hard_reset(node, &run, limits).map_err(|e| e.0)?;
                Some(Operator::new(&factory, mode).map_err(|e| e.0)?)
            }
            None => None,
        };
        let transitions = services::transitions(node, &run, limits)
            .map_err(|e| e.0)?
            .subscriber_builder()
            .create()
            .map_err(|e| format!("cannot subscribe to transitions: {e:?}"))?;
        let snapshot = services::snapshot(node, &run, limits)
            .map_err(|e| e.0)?
            .publisher_builder()
            .initial_max_slice_len(layout.floats())
            .max_loaned_samples(1)
            .create()
            .map_err(|e| format!("cannot publish snapshots: {e:?}"))?;
        let control = services::control(node, &run, limits)
            .map_err(|e| e.0)?
            .publisher_builder()
            .create()
            .map_err(|e| format!("cannot publish the run control: {e:?}"))?;
        let mut learner = Learner {
            config: config.clone(),
            layout,
            replay,
            forward: Trainee::new(forward, obs, act, true),
            reset: Trainee::new(reset, obs, act, lnt),
            rng: seeding::rng(root, &["learner", "sample"], 0),
            transitions,
            snapshot,
            control,
            operator,
            actors: vec![ActorView::default(); config.run.actors],
            snapshot_buf: vec![0.0; layout.floats()],
            version: 0,
            since_snapshot: 0,
            generation: 0,
            last_control: RunControl {
                generation: u64::MAX,
                ..RunControl::default()
            },
            stopping: false,
            records: 0,
            refused: 0,
            lag_sum: 0.0,
            lag_n: 0,
        };
        learner.publish_snapshot()?;
        learner.publish_control()?;
        Ok(learner)
    }

    /// The configuration.
    pub fn config(&self) -> &TrainConfig {
        &self.config
    }

    /// The snapshot layout.
    pub fn layout(&self) -> &SnapshotLayout {
        &self.layout
    }

    /// What the learner knows of each actor.
    pub fn actors(&self) -> &[ActorView] {
        &self.actors
    }

    /// The actors' counters over all their processes, summed.
    pub fn counters(&self) -> Counters {
        let mut c = Counters::default();
        for a in &self.actors {
            c.add(&a.total());
        }
        c
    }

    /// Decisions of all actors over all their processes (env steps and early aborts).
    pub fn work(&self) -> u64 {
        self.counters().decisions()
    }

    /// Updates done by the forward and the reset agent.
    pub fn updates(&self) -> (u64, u64) {
        (self.forward.agent.updates(), self.reset.agent.updates())
    }

    /// The latest published snapshot and its version.
    pub fn snapshot(&self) -> (&[f32], u64) {
        (&self.snapshot_buf, self.version)
    }

    /// Records taken into the replay, and records refused (a non-finite value).
    pub fn records(&self) -> (u64, u64) {
        (self.records, self.refused)
    }

    /// The replay buffer.
    pub fn replay(&self) -> &Replay {
        &self.replay
    }

    /// The two agents.
    pub fn agents(&self) -> (&Ddpg, &Ddpg) {
        (&self.forward.agent, &self.reset.agent)
    }

    /// The two agents, for restoring a checkpoint.
    pub fn agents_mut(&mut self) -> (&mut Ddpg, &mut Ddpg) {
        (&mut self.forward.agent, &mut self.reset.agent)
    }

    /// The replay, for restoring a checkpoint.
    pub fn replay_mut(&mut self) -> &mut Replay {
        &mut self.replay
    }

    /// The updates the forward and the reset agent still owe for the data taken.
    pub fn owed_updates(&self) -> (f64, f64) {
        (self.forward.owed, self.reset.owed)
    }

    /// Continues from a checkpoint's counts: each rank's earlier processes took `per_rank`, the
    /// agents still owed `owed` updates, and the last snapshot had version `version` (the
    /// current networks are published as the next).
    pub fn resume_counts(
        &mut self,
        per_rank: &[Counters],
        owed: (f64, f64),
        version: u64,
    ) -> Result<(), String> {
        if per_rank.len() != self.actors.len() {
            return Err(format!(
                "the checkpoint has {} actor ranks, the run {}",
                per_rank.len(),
                self.actors.len()
            ));
        }
        for (view, c) in self.actors.iter_mut().zip(per_rank) {
            view.retired = *c;
        }
        (self.forward.owed, self.reset.owed) = owed;
        self.version = version;
        self.publish_snapshot()
    }

    /// The random stream that draws the minibatches (saved with a checkpoint).
    pub fn rng(&self) -> &Rng {
        &self.rng
    }

    /// Takes over a saved sampling stream.
    pub fn set_rng(&mut self, rng: Rng) {
        self.rng = rng;
    }

    /// The mean snapshot versions between the policy that chose a transition and the newest,
    /// since the last call.
    pub fn take_policy_lag(&mut self) -> f64 {
        let lag = if self.lag_n == 0 {
            0.0
        } else {
            self.lag_sum / self.lag_n as f64
        };
        (self.lag_sum, self.lag_n) = (0.0, 0);
        lag
    }

    /// The latest losses of the forward and reset agents.
    pub fn last_stats(&self) -> (Option<UpdateStats>, Option<UpdateStats>) {
        (self.forward.last, self.reset.last)
    }

    /// Whether every actor has used up its share of the budget.
    pub fn budget_spent(&self) -> bool {
        let share = self.share();
        self.actors.iter().all(|a| a.finished(share))
    }

    /// Whether every update the data paid for is done (so the number of updates is the data
    /// times the update-to-data ratio, however fast the actors ran).
    pub fn caught_up(&self) -> bool {
        let owes = |t: &Trainee, p: Phase| t.owed >= 1.0 && t.ready(&self.replay, p);
        !owes(&self.forward, Phase::Forward) && !owes(&self.reset, Phase::Reset)
    }

    /// Whether the run is over: the budget spent and paid for.
    pub fn done(&self) -> bool {
        self.budget_spent() && self.caught_up()
    }

    /// Each actor's share of the env-step budget.
    fn share(&self) -> u64 {
        self.config.run.steps.div_ceil(self.actors.len() as u64)
    }

    /// One iteration. Returns whether it did anything (took data or updated).
    pub fn poll(&mut self) -> Result<bool, String> {
        if let Some(op) = &mut self.operator {
            op.serve().map_err(|e| e.0)?;
        }
        let took = self.take_transitions()?;
        let mut updated = 0;
        while updated < UPDATES_PER_POLL {
            let f = self.forward.owed >= 1.0 && self.forward.ready(&self.replay, Phase::Forward);
            let r = self.reset.owed >= 1.0 && self.reset.ready(&self.replay, Phase::Reset);
            if !f && !r {
                break;
            }
            if f {
                self.update(Phase::Forward)?;
            }
            if r {
                self.update(Phase::Reset)?;
            }
            updated += 1;
        }
        self.publish_control()?;
        Ok(took || updated > 0)
    }

    fn take_transitions(&mut self) -> Result<bool, String> {
        let mut took = false;
        let utd = self.config.learner.updates_per_step;
        let both = self.config.learner.cadence == Cadence::Both;
        while let Some(batch) = self
            .transitions
            .receive()
            .map_err(|e| format!("transitions: {e:?}"))?
        {
            took = true;
            let Some(view) = self.actors.get_mut(batch.actor as usize) else {
                return Err(format!(
                    "a transition batch from actor {}, the run has {}",
                    batch.actor,
                    self.actors.len()
                ));
            };
            view.take(&batch);
            for record in &batch.records[..batch.len as usize] {
                if self.replay.push_record(record).is_err() {
                    self.refused += 1;
                    continue;
                }
                self.records += 1;
                self.lag_sum += self.version.saturating_sub(record.policy_version) as f64;
                self.lag_n += 1;
                let phase = record.phase();
                for (agent, p) in [
                    (&mut self.forward, Phase::Forward),
                    (&mut self.reset, Phase::Reset),
                ] {
                    if agent.learns && (both || phase == p) && agent.ready(&self.replay, p) {
                        agent.owed += utd;
                    }
                }
            }
        }
        Ok(took)
    }

    fn update(&mut self, phase: Phase) -> Result<(), String> {
        let decay = match phase {
            Phase::Forward => &self.forward,
            Phase::Reset => &self.reset,
        }
        .agent
        .config()
        .lr_decay;
        let lr_scale = (decay != LrDecay::Constant)
            .then(|| decay.factor(self.counters().env_steps(), self.config.run.steps));
        let trainee = match phase {
            Phase::Forward => &mut self.forward,
            Phase::Reset => &mut self.reset,
        };
        for b in &mut trainee.batches {
            self.replay
                .sample_into(phase, b, &mut self.rng)
                .map_err(|e| e.0)?;
        }
        if let Some(scale) = lr_scale {
            trainee.agent.set_lr_scale(scale);
        }
        trainee.last = Some(trainee.agent.update(&trainee.batches));
        trainee.owed -= 1.0;
        let primary = if self.reset.learns {
            Phase::Reset
        } else {
            Phase::Forward
        };
        if phase == primary {
            self.since_snapshot += 1;
            if self.since_snapshot >= self.config.learner.snapshot_every {
                self.publish_snapshot()?;
            }
        }
        Ok(())
    }

    /// Publishes the current networks as the next snapshot version.
    pub fn publish_snapshot(&mut self) -> Result<(), String> {
        self.layout.write(
            self.forward.agent.params(),
            self.reset.agent.params(),
            &mut self.snapshot_buf,
        );
        self.version += 1;
        self.since_snapshot = 0;
        let mut sample = self
            .snapshot
            .loan_slice_uninit(self.snapshot_buf.len())
            .map_err(|e| format!("cannot loan a snapshot: {e:?}"))?;
        *sample.user_header_mut() = SnapshotHeader {
            version: self.version,
            learner_updates: self.forward.agent.updates() + self.reset.agent.updates(),
            env_steps: self.counters().env_steps(),
            layout_hash: self.layout.hash(),
            floats: self.snapshot_buf.len() as u64,
        };
        sample
            .write_from_slice(&self.snapshot_buf)
            .send()
            .map_err(|e| format!("cannot send a snapshot: {e:?}"))?;
        Ok(())
    }

    /// The control for every rank: an actor may run `step_slack` decisions (shared among the
    /// unfinished ranks) beyond the work whose updates are paid, and its process may take its
    /// rank's share of the budget less what earlier processes of the rank took.
    fn control_now(&self) -> RunControl {
        let primary = if self.reset.learns {
            &self.reset
        } else {
            &self.forward
        };
        let utd = self.config.learner.updates_per_step;
        let owed_work = (primary.owed.max(0.0) / utd) as u64;
        let share = self.share();
        let active = self.actors.iter().filter(|a| !a.finished(share)).count().max(1) as u64;
        let headroom = self.config.learner.step_slack.saturating_sub(owed_work) / active;
        let mut c = RunControl {
            state: if self.stopping {
                RunControl::STOP
            } else {
                RunControl::RUN
            },
            ..RunControl::default()
        };
        for (rank, a) in self.actors.iter().enumerate() {
            c.allowance[rank] = a.work() + headroom;
            c.env_step_cap[rank] = share.saturating_sub(a.retired.env_steps());
        }
        c
    }

    fn publish_control(&mut self) -> Result<(), String> {
        let c = self.control_now();
        let same = (c.state, c.allowance, c.env_step_cap)
            == (
                self.last_control.state,
                self.last_control.allowance,
                self.last_control.env_step_cap,
            );
        if same {
            // A late or restarted reader gets the latest snapshot and control once the publisher
            // looks for new connections.
            self.snapshot
                .update_connections()
                .map_err(|e| format!("snapshot connections: {e:?}"))?;
            self.control
                .update_connections()
                .map_err(|e| format!("control connections: {e:?}"))?;
            return Ok(());
        }
        self.send_control(c)
    }

    fn send_control(&mut self, mut c: RunControl) -> Result<(), String> {
        self.generation += 1;
        c.generation = self.generation;
        self.control
            .send_copy(c)
            .map_err(|e| format!("cannot send the run control: {e:?}"))?;
        self.last_control = c;
        Ok(())
    }

    /// Repeats the current control (a heartbeat that tells waiting actors the learner lives).
    pub fn heartbeat(&mut self) -> Result<(), String> {
        self.send_control(self.control_now())
    }

    /// Tells every actor to stop.
    pub fn stop(&mut self) -> Result<(), String> {
        self.stopping = true;
        self.send_control(self.control_now())
    }

    /// The mean spread (standard deviation over the ensemble) of the reset critics' Q on up to
    /// `n` recent entries of the replay.
    pub fn reset_q_spread(&self, n: usize) -> Option<f64> {
        let len = self.replay.len();
        if len == 0 || !self.reset.learns {
            return None;
        }
        let mut ensemble = QEnsemble::new(&self.layout.reset, self.reset.agent.params());
        let (mut sum, mut count, mut q) = (0.0, 0, Vec::new());
        for i in len.saturating_sub(n)..len {
            let e = self.replay.get(i);
            if e.abort {
                continue;
            }
            ensemble.q_values_exact(e.obs, e.action, &mut q);
            let mean = q.iter().map(|&v| f64::from(v)).sum::<f64>() / q.len() as f64;
            let var = q.iter().map(|&v| (f64::from(v) - mean).powi(2)).sum::<f64>() / q.len() as f64;
            sum += var.sqrt();
            count += 1;
        }
        (count > 0).then(|| sum / f64::from(count))
    }
}
