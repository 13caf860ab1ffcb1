//! The evaluator thread: evaluates snapshots by the paper's protocol (the forward policy, or the
//! reset policy when the run's skill is the reset) and by the reset evaluation while training
//! goes on. Requests carry the env-step count they were taken at, so the history does
//! not depend on how fast the thread runs.

use lnt_evaluator::protocol::{Evaluation, Evaluator};
use lnt_nn::snapshot::SnapshotLayout;
use lnt_shared::profile;
use std::sync::mpsc::{Receiver, Sender, channel};
use std::thread::JoinHandle;

/// The thread and its two channels.
pub struct EvalWorker {
    requests: Option<Sender<(u64, Vec<f32>)>>,
    results: Receiver<(u64, Result<Evaluation, String>)>,
    thread: Option<JoinHandle<()>>,
    pending: usize,
}

impl EvalWorker {
    /// Starts the thread, which runs `evaluator` on snapshots of `layout`.
    pub fn start(mut evaluator: Evaluator, layout: SnapshotLayout) -> Result<Self, String> {
        let (req_tx, req_rx) = channel::<(u64, Vec<f32>)>();
        let (res_tx, res_rx) = channel();
        let thread = std::thread::Builder::new()
            .name("lnt-evaluator".into())
            .spawn(move || {
                for (at, snapshot) in req_rx {
                    let e = profile::timed("evaluator", "evaluate", || {
                        evaluator.evaluate_snapshot(&layout, &snapshot)
                    });
                    if res_tx.send((at, e)).is_err() {
                        break;
                    }
                }
            })
            .map_err(|e| format!("cannot start the evaluator thread: {e}"))?;
        Ok(EvalWorker {
            requests: Some(req_tx),
            results: res_rx,
            thread: Some(thread),
            pending: 0,
        })
    }

    /// Asks for an evaluation of `snapshot` at env step `at`.
    pub fn request(&mut self, at: u64, snapshot: Vec<f32>) {
        if let Some(tx) = &self.requests
            && tx.send((at, snapshot)).is_ok()
        {
            self.pending += 1;
        }
    }

    /// The evaluations finished since the last call, in the order requested; an error if one
    /// failed (the env's Python raised).
    pub fn finished(&mut self) -> Result<Vec<(u64, Evaluation)>, String> {
        let done: Vec<_> = self.results.try_iter().collect();
        self.pending -= done.len();
        done.into_iter().map(|(at, e)| e.map(|e| (at, e))).collect()
    }

    /// Waits for every requested evaluation and stops the thread.
    pub fn drain(mut self) -> Result<Vec<(u64, Evaluation)>, String> {
        self.requests = None;
        let done: Vec<_> = self.results.iter().collect();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        done.into_iter().map(|(at, e)| e.map(|e| (at, e))).collect()
    }
}
