//! The adder: turns the controller's ticks into [`TransitionRecord`]s and sends them to the
//! learner in batches, with the actor's counters riding along.

use iceoryx2::port::publisher::Publisher;
use iceoryx2::service::Service;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use lnt_controller::Counters;
use lnt_shared::ipc::IpcError;
use lnt_shared::ipc::messages::{BATCH_LEN, MAX_ACT, MAX_OBS, TransitionBatch, TransitionRecord};
use lnt_shared::profile;
use std::time::{Duration, Instant};

/// Batches and sends one actor's transitions.
pub struct Adder<S: Service> {
    publisher: Publisher<S, TransitionBatch, ()>,
    batch: Box<TransitionBatch>,
    ipc: Duration,
    started: Instant,
    reported_work: u64,
    sent: Option<Instant>,
}

impl<S: Service> Adder<S> {
    /// An adder for process `incarnation` of actor `rank`, of a task with the given dimensions.
    pub fn new(
        factory: &PortFactory<S, TransitionBatch, ()>,
        rank: u32,
        incarnation: u32,
        obs_dim: usize,
        act_dim: usize,
    ) -> Result<Self, IpcError> {
        if obs_dim > MAX_OBS || act_dim > MAX_ACT {
            return Err(IpcError(format!(
                "the task's observation ({obs_dim}) or action ({act_dim}) is larger than a transition carries ({MAX_OBS}, {MAX_ACT})"
            )));
        }
        let publisher = factory
            .publisher_builder()
            .create()
            .map_err(|e| IpcError(format!("cannot create the transitions publisher: {e:?}")))?;
        let batch = Box::new(TransitionBatch {
            actor: rank,
            incarnation,
            len: 0,
            reserved: 0,
            seq: 0,
            obs_dim: obs_dim as u32,
            act_dim: act_dim as u32,
            counters: Counters::default(),
            ipc_seconds: 0.0,
            busy_seconds: 0.0,
            records: [TransitionRecord::default(); BATCH_LEN],
        });
        Ok(Adder {
            publisher,
            batch,
            ipc: Duration::ZERO,
            started: Instant::now(),
            reported_work: 0,
            sent: None,
        })
    }

    /// Adds one record; sends the batch when it is full.
    pub fn add(&mut self, record: TransitionRecord, counters: &Counters) -> Result<(), IpcError> {
        self.batch.records[self.batch.len as usize] = record;
        self.batch.len += 1;
        if self.batch.len as usize == BATCH_LEN {
            self.flush(counters)?;
        }
        Ok(())
    }

    /// Sends what is batched (possibly nothing but the counters).
    pub fn flush(&mut self, counters: &Counters) -> Result<(), IpcError> {
        let _s = profile::scope("actor", "send transitions");
        let t = Instant::now();
        self.batch.counters = *counters;
        self.batch.ipc_seconds = self.ipc.as_secs_f64();
        self.batch.busy_seconds = self.started.elapsed().as_secs_f64();
        self.publisher
            .send_copy(*self.batch)
            .map_err(|e| IpcError(format!("cannot send transitions: {e:?}")))?;
        self.batch.seq += 1;
        self.batch.len = 0;
        self.reported_work = counters.decisions();
        self.sent = Some(Instant::now());
        self.ipc += t.elapsed();
        Ok(())
    }

    /// The process's incarnation, as its batches carry it.
    pub fn incarnation(&self) -> u32 {
        self.batch.incarnation
    }

    /// Whether nothing has been sent for `quiet` (or ever).
    pub fn silent_for(&self, quiet: Duration) -> bool {
        self.sent.is_none_or(|t| t.elapsed() >= quiet)
    }

    /// Whether the learner has yet to hear of some of these decisions: records still batched, or
    /// counts that moved without a record (aborts that record nothing). The learner pays out an
    /// actor's allowance from the counts it last heard, so an actor at its allowance must send them.
    pub fn unreported(&self, counters: &Counters) -> bool {
        self.pending() > 0 || counters.decisions() != self.reported_work
    }

    /// Records batched but not sent yet.
    pub fn pending(&self) -> usize {
        self.batch.len as usize
    }

    /// Time spent in IPC calls so far (sending here, and whatever the caller adds).
    pub fn ipc_time(&self) -> Duration {
        self.ipc
    }

    /// Counts `d` as IPC time (for calls the actor makes elsewhere, such as snapshot reads).
    pub fn add_ipc_time(&mut self, d: Duration) {
        self.ipc += d;
    }
}
