//! What the learner knows of its actors: each rank's counters over all the processes it has had
//! (a restarted actor is a new process whose counters start again from zero), and the batches
//! lost between the ones received.

use lnt_controller::Counters;
use lnt_shared::ipc::messages::{RunControl, TransitionBatch};

/// What the learner knows of one actor rank.
#[derive(Clone, Copy, Debug, Default)]
pub struct ActorView {
    /// The counters of its current process, from its latest batch.
    pub counters: Counters,
    /// The counters of its earlier processes, summed (and what a resumed run's checkpoint says
    /// the rank took before).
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

    /// Takes the bookkeeping of one batch from this rank.
    pub fn take(&mut self, batch: &TransitionBatch) {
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
        self.counters = batch.counters;
        (self.ipc_s, self.busy_s) = (batch.ipc_seconds, batch.busy_seconds);
    }
}

/// The counters of all `actors` over all their processes, summed.
pub fn total(actors: &[ActorView]) -> Counters {
    let mut c = Counters::default();
    for a in actors {
        c.add(&a.total());
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use lnt_shared::ipc::messages::{BATCH_LEN, TransitionRecord};

    fn batch(incarnation: u32, seq: u64, forward_steps: u64) -> TransitionBatch {
        TransitionBatch {
            actor: 0,
            incarnation,
            len: 0,
            reserved: 0,
            seq,
            obs_dim: 1,
            act_dim: 1,
            counters: Counters {
                forward_steps,
                ..Counters::default()
            },
            ipc_seconds: 0.0,
            busy_seconds: 0.0,
            records: [TransitionRecord::default(); BATCH_LEN],
        }
    }

    #[test]
    fn a_restarted_process_adds_to_what_the_rank_took_and_gaps_count_as_dropped() {
        let mut v = ActorView::default();
        v.take(&batch(7, 0, 10));
        v.take(&batch(7, 3, 25));
        assert_eq!((v.total().forward_steps, v.dropped, v.processes), (25, 2, 1));
        v.take(&batch(8, 0, 4));
        assert_eq!((v.total().forward_steps, v.work(), v.processes), (29, 4, 2));
        assert!(v.finished(29) && !v.finished(30));
        assert_eq!(total(&[v, v]).forward_steps, 58);
    }
}
