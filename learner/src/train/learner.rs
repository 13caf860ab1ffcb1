//! The learner of a training run: one replay of both agents' experience, both DDPG agents, the
//! [`UpdateSchedule`] that the data pays into, and the ports to the actors. Each step is explicit
//! and takes plain data: [`Learner::ingest`] stores records and credits updates,
//! [`Learner::train`] does the updates owed, [`Learner::poll`] is one round over the ports
//! (receive, train, publish the run control). The same learner serves actor processes and, in
//! an in-process run, actors stepped beside it.

use super::actors::{self, ActorView};
use super::checkpointing::Resumed;
use super::error::TrainError;
use super::relabel::Relabel;
use super::schedule::{Eligible, UpdateSchedule};
use super::snapshots::SnapshotPublisher;
use super::trainee::Trainee;
use crate::ddpg::{Ddpg, UpdateStats};
use crate::replay::{Replay, SampleFor};
use iceoryx2::node::Node;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::service::Service;
use lnt_controller::{Counters, Phase};
use lnt_envs::rewards::ResetPotential;
use lnt_nn::snapshot::SnapshotLayout;
use lnt_seeding::{self as seeding, Rng};
use lnt_shared::checkpoint::CheckpointError;
use lnt_shared::ipc::messages::{RunControl, TransitionBatch, TransitionRecord, flags};
use lnt_shared::ipc::{IpcError, RunName, services};
use lnt_shared::profile;
use lnt_shared::train_config::TrainConfig;

/// Counts of the records taken, for the metrics.
#[derive(Clone, Copy, Debug, Default)]
struct Intake {
    records: u64,
    refused: u64,
    lag_sum: f64,
    lag_n: u64,
}

/// The learner's side of a run.
pub struct Learner<S: Service> {
    config: TrainConfig,
    layout: SnapshotLayout,
    replay: Replay,
    forward: Trainee,
    reset: Trainee,
    /// The fall agent, with `lnt.fall_check`: it learns beside the reset agent, update for update,
    /// on the reset agent's kind of minibatch, and its critics judge actions for the fall check.
    fall: Option<Trainee>,
    /// The forward and reset agents' minibatch stream.
    rng: Rng,
    /// The fall agent's own minibatch stream, so that the fall check leaves the other agents'
    /// draws, and a run whose check refuses nothing, as they are without it.
    fall_rng: Rng,
    schedule: UpdateSchedule,
    actors: Vec<ActorView>,
    intake: Intake,
    transitions: Subscriber<S, TransitionBatch, ()>,
    snapshots: SnapshotPublisher<S>,
    control: Publisher<S, RunControl, ()>,
    last_control: Option<RunControl>,
    generation: u64,
    stopping: bool,
    /// The task's reset potential, with `reset.potential_shaping` > 0.
    reset_potential: Option<ResetPotential>,
}

/// Rounds of updates one [`Learner::train`] may do before the caller looks at the actors again.
const UPDATE_ROUNDS_PER_POLL: usize = 4;

impl<S: Service> Learner<S> {
    /// The learner of the run `config` describes; it publishes the first snapshot (the fresh
    /// networks) and the first run control at once.
    pub fn new(node: &Node<S>, config: &TrainConfig) -> Result<Self, TrainError> {
        let run = RunName::new(&config.run.name)?;
        let limits = config.limits();
        let probe = config.make_env()?;
        let (obs, act) = (probe.observation_space().size(), probe.action_space().size());
        let layout = config.snapshot_layout(obs, act);
        let root = config.run.seed;
        let reset_goal = config.reset_goal(probe.as_ref())?;
        let agent = |c, name, goal| {
            let seed = seeding::derive(root, &["learner", name], 0);
            Ddpg::new_conditioned(c, obs, act, goal, seed).map_err(TrainError::Agent)
        };
        let mut forward = agent(&config.forward, "forward", None)?;
        let mut reset = agent(
            &config.reset,
            "reset",
            reset_goal.as_ref().map(|g| g.start.clone()),
        )?;
        forward.set_profile_group("forward agent");
        reset.set_profile_group("reset agent");
        let fall_config = config.fall_agent();
        let fall = match &fall_config {
            Some(c) => {
                let mut a = agent(c, "fall", None)?;
                a.set_profile_group("fall agent");
                Some(a)
            }
            None => None,
        };
        // The snapshot's layout is what actors and the evaluator read the arenas by.
        assert!(
            *forward.acting_layout() == layout.forward
                && *reset.acting_layout() == layout.reset
                && fall.as_ref().map(|f| *f.acting_layout()) == layout.fall,
            "the agents' networks are the snapshot layout's"
        );
        let reset_potential = config.reset_shaping_potential(probe.as_ref())?;
        let relabel = reset_goal.map(|g| {
            let c = &config.reset;
            Relabel::new(g, c.goal_relabel, probe.episode_steps(), obs, act, c.batch_size)
        });
        let capacity = config.forward.replay_capacity.max(config.reset.replay_capacity);
        let replay = Replay::new(obs, act, capacity)?;
        let transitions = services::transitions(node, &run, limits)?
            .subscriber_builder()
            .create()
            .map_err(|e| IpcError(format!("cannot subscribe to transitions: {e:?}")))?;
        let snapshots = SnapshotPublisher::new(
            &services::snapshot(node, &run, limits)?,
            layout,
            config.learner.snapshot_every,
        )?;
        let control = services::control(node, &run, limits)?
            .publisher_builder()
            .create()
            .map_err(|e| IpcError(format!("cannot publish the run control: {e:?}")))?;
        let mut learner = Learner {
            config: config.clone(),
            layout,
            replay,
            forward: Trainee::new(forward, None),
            reset: Trainee::new(reset, relabel),
            fall: fall.map(|a| Trainee::new(a, None)),
            rng: seeding::rng(root, &["learner", "sample"], 0),
            fall_rng: seeding::rng(root, &["learner", "fall sample"], 0),
            schedule: UpdateSchedule::new(config),
            actors: vec![ActorView::default(); config.run.actors],
            intake: Intake::default(),
            transitions,
            snapshots,
            control,
            last_control: None,
            generation: 0,
            stopping: false,
            reset_potential,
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
        actors::total(&self.actors)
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
        self.snapshots.latest()
    }

    /// Records taken into the replay, and records refused (a non-finite value).
    pub fn records(&self) -> (u64, u64) {
        (self.intake.records, self.intake.refused)
    }

    /// The replay buffer.
    pub fn replay(&self) -> &Replay {
        &self.replay
    }

    /// The two agents.
    pub fn agents(&self) -> (&Ddpg, &Ddpg) {
        (&self.forward.agent, &self.reset.agent)
    }

    /// The fall agent, with `lnt.fall_check`.
    pub fn fall_agent(&self) -> Option<&Ddpg> {
        self.fall.as_ref().map(|t| &t.agent)
    }

    /// The current networks as a snapshot of [`Learner::layout`].
    pub fn current_snapshot(&self) -> Vec<f32> {
        let mut out = vec![0.0; self.layout.floats()];
        let fall = self.fall.as_ref().map(|t| t.agent.acting_params());
        self.layout.write(
            &self.forward.agent.acting_params(),
            &self.reset.agent.acting_params(),
            fall.as_deref(),
            &mut out,
        );
        out
    }

    /// The update schedule.
    pub fn schedule(&self) -> &UpdateSchedule {
        &self.schedule
    }

    /// The random stream that draws the minibatches (saved with a checkpoint).
    pub fn rng(&self) -> &Rng {
        &self.rng
    }

    /// The fall agent's minibatch stream, in a run with a fall agent.
    pub fn fall_rng(&self) -> Option<&Rng> {
        self.fall.as_ref().map(|_| &self.fall_rng)
    }

    /// The latest losses of the forward and reset agents.
    pub fn last_stats(&self) -> (Option<UpdateStats>, Option<UpdateStats>) {
        (self.forward.last, self.reset.last)
    }

    /// Continues from a checkpoint: both agents, the replay, the sampling stream, the updates
    /// still owed, what each rank's earlier processes took, and the last snapshot's version
    /// (the current networks are published as the next).
    pub fn resume(&mut self, saved: Resumed) -> Result<(), TrainError> {
        if saved.per_rank.len() != self.actors.len() {
            return Err(CheckpointError(format!(
                "the checkpoint has {} actor ranks, the run {}",
                saved.per_rank.len(),
                self.actors.len()
            ))
            .into());
        }
        let (forward_stats, reset_stats) = saved.obs_stats;
        let agents = [
            ("forward", &mut self.forward.agent, saved.forward, forward_stats),
            ("reset", &mut self.reset.agent, saved.reset, reset_stats),
        ];
        for (name, agent, state, stats) in agents {
            agent
                .restore(state)
                .and_then(|()| agent.restore_obs_stats(stats))
                .map_err(|e| CheckpointError(format!("the checkpoint's {name} agent: {e}")))?;
        }
        match (&mut self.fall, saved.fall) {
            (Some(t), Some(state)) => {
                t.agent
                    .restore(state)
                    .map_err(|e| CheckpointError(format!("the checkpoint's fall agent: {e}")))?;
                self.fall_rng = saved.fall_rng.ok_or_else(|| {
                    CheckpointError(
                        "the checkpoint's fall agent has no minibatch stream of its own (an \
                         earlier build drew its minibatches from the other agents' stream); \
                         start the run again"
                            .into(),
                    )
                })?;
            }
            (None, None) => {}
            (mine, _) => {
                let e = if mine.is_some() {
                    "the run has a fall agent (lnt.fall_check) and the checkpoint none"
                } else {
                    "the checkpoint has a fall agent and the run none (lnt.fall_check)"
                };
                return Err(CheckpointError(e.into()).into());
            }
        }
        self.replay = saved.replay;
        self.rng = saved.rng;
        for (view, c) in self.actors.iter_mut().zip(&saved.per_rank) {
            view.retired = *c;
        }
        self.schedule.set_owed(saved.owed);
        self.snapshots.set_version(saved.snapshot_version);
        self.publish_snapshot()
    }

    /// The mean snapshot versions between the policy that chose a transition and the newest,
    /// since the last call.
    pub fn take_policy_lag(&mut self) -> f64 {
        let i = &mut self.intake;
        let lag = if i.lag_n == 0 {
            0.0
        } else {
            i.lag_sum / i.lag_n as f64
        };
        (i.lag_sum, i.lag_n) = (0.0, 0);
        lag
    }

    fn eligible(&self) -> Eligible {
        Eligible {
            forward: self.replay.eligible(SampleFor::Forward, self.forward.rules()),
            reset: self.replay.eligible(SampleFor::Reset, self.reset.rules()),
        }
    }

    /// Whether every actor has used up its share of the budget.
    pub fn budget_spent(&self) -> bool {
        self.schedule.budget_spent(&self.actors)
    }

    /// Whether every update the data paid for is done (so the number of updates is the data
    /// times the update-to-data ratio, however fast the actors ran).
    pub fn caught_up(&self) -> bool {
        self.schedule.caught_up(self.eligible())
    }

    /// Whether the run is over: the budget spent and paid for.
    pub fn done(&self) -> bool {
        self.budget_spent() && self.caught_up()
    }

    /// Stores `records` in the replay (refusing, and counting, any with a non-finite value) and
    /// credits the updates they pay for.
    pub fn ingest(&mut self, records: &[TransitionRecord]) {
        let version = self.snapshots.latest().1;
        for record in records {
            if self.replay.push(record).is_err() {
                self.intake.refused += 1;
                continue;
            }
            self.intake.records += 1;
            if record.flags & flags::ABORT == 0 {
                // A state counts once: an aborted action's state is also the next step's.
                let obs = &record.obs[..self.replay.dims().0];
                self.forward.agent.observe(obs);
                self.reset.agent.observe(obs);
            }
            self.intake.lag_sum += version.saturating_sub(record.policy_version) as f64;
            self.intake.lag_n += 1;
            self.schedule.record(record.phase(), self.eligible());
        }
    }

    /// Takes every batch that has arrived. Returns whether there was any.
    pub fn receive(&mut self) -> Result<bool, TrainError> {
        let mut took = false;
        while let Some(batch) = self
            .transitions
            .receive()
            .map_err(|e| IpcError(format!("transitions: {e:?}")))?
        {
            took = true;
            let n = self.actors.len();
            let Some(view) = self.actors.get_mut(batch.actor as usize) else {
                let e = format!("a transition batch from actor {}, the run has {n}", batch.actor);
                return Err(IpcError(e).into());
            };
            view.take(&batch);
            self.ingest(&batch.records[..batch.len as usize]);
        }
        Ok(took)
    }

    /// Does up to a few rounds of the updates owed (a round: one update of each agent that owes
    /// one). Returns how many rounds it did.
    pub fn train(&mut self) -> Result<usize, TrainError> {
        let mut rounds = 0;
        while rounds < UPDATE_ROUNDS_PER_POLL {
            let eligible = self.eligible();
            let f = self.schedule.owes(Phase::Forward, eligible);
            let r = self.schedule.owes(Phase::Reset, eligible);
            if !f && !r {
                break;
            }
            if f && r && self.schedule.pacing() == Phase::Reset {
                self.update_both()?;
            } else {
                if f {
                    self.update(Phase::Forward)?;
                }
                if r {
                    self.update(Phase::Reset)?;
                }
            }
            rounds += 1;
        }
        Ok(rounds)
    }

    /// One round over the ports: take the data, do the updates it paid for, tell the actors how
    /// far they may go. Returns whether it did anything (took data or updated).
    pub fn poll(&mut self) -> Result<bool, TrainError> {
        let took = profile::timed("learner", "receive transitions", || self.receive())?;
        let rounds = self.train()?;
        profile::timed("learner", "run control", || self.publish_control())?;
        Ok(took || rounds > 0)
    }

    /// Publishes the current networks as the next snapshot version.
    pub fn publish_snapshot(&mut self) -> Result<(), TrainError> {
        let _s = profile::scope("learner", "publish snapshot");
        let updates = self.forward.agent.updates() + self.reset.agent.updates();
        let steps = self.counters().env_steps();
        let snapshot = self.current_snapshot();
        Ok(self.snapshots.publish(&snapshot, updates, steps)?)
    }

    fn publish_control(&mut self) -> Result<(), TrainError> {
        let c = self.schedule.control(&self.actors, self.stopping);
        let same = self.last_control.is_some_and(|last| {
            (c.state, c.allowance, c.env_step_cap, c.counted_incarnation)
                == (
                    last.state,
                    last.allowance,
                    last.env_step_cap,
                    last.counted_incarnation,
                )
        });
        if same {
            // A late or restarted reader gets the latest snapshot and control once the publisher
            // looks for new connections.
            self.snapshots.update_connections()?;
            self.control
                .update_connections()
                .map_err(|e| IpcError(format!("control connections: {e:?}")))?;
            return Ok(());
        }
        self.send_control(c)
    }

    fn send_control(&mut self, mut c: RunControl) -> Result<(), TrainError> {
        self.generation += 1;
        c.generation = self.generation;
        self.control
            .send_copy(c)
            .map_err(|e| IpcError(format!("cannot send the run control: {e:?}")))?;
        self.last_control = Some(c);
        Ok(())
    }

    /// Repeats the current control (a heartbeat that tells waiting actors the learner lives).
    pub fn heartbeat(&mut self) -> Result<(), TrainError> {
        self.send_control(self.schedule.control(&self.actors, self.stopping))
    }

    /// Tells every actor to stop.
    pub fn stop(&mut self) -> Result<(), TrainError> {
        self.stopping = true;
        self.heartbeat()
    }
}

#[path = "learner_updates.rs"]
mod updates;
