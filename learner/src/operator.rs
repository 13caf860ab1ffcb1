//! The operator answers the actors' hard-reset requests. By default it is the simulator: every
//! request is granted at once and the actor's env samples its initial state itself. With
//! `--manual-resets` it is a person at the terminal, for a real robot: each request is shown,
//! and answered when they press Enter after resetting the world. The operator never blocks the
//! learner: requests wait in a queue and lines arrive from a reader thread.

use iceoryx2::active_request::ActiveRequest;
use iceoryx2::port::server::Server;
use iceoryx2::service::Service;
use iceoryx2::service::port_factory::request_response::PortFactory;
use lnt_shared::ipc::IpcError;
use lnt_shared::ipc::messages::{HardResetRequest, HardResetResponse};
use std::collections::VecDeque;
use std::sync::mpsc::{Receiver, TryRecvError, channel};

/// Who performs hard resets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OperatorMode {
    /// The simulator resets itself.
    Simulator,
    /// A person resets the world and confirms on the terminal.
    Manual,
}

type Request<S> = ActiveRequest<S, HardResetRequest, (), HardResetResponse, ()>;

/// The operator of a run, shared by the run's loop and the waits of its in-process actors (all
/// in one thread).
pub type SharedOperator<S> = std::rc::Rc<std::cell::RefCell<Operator<S>>>;

/// The hard-reset server of a run.
pub struct Operator<S: Service> {
    server: Server<S, HardResetRequest, (), HardResetResponse, ()>,
    mode: OperatorMode,
    waiting: VecDeque<Request<S>>,
    confirmations: Option<Receiver<()>>,
    served: u64,
}

impl<S: Service> Operator<S> {
    /// Serves the run's hard-reset service. In manual mode, reads confirmations from standard
    /// input on a thread of its own.
    pub fn new(
        factory: &PortFactory<S, HardResetRequest, (), HardResetResponse, ()>,
        mode: OperatorMode,
    ) -> Result<Self, IpcError> {
        let server = factory
            .server_builder()
            .create()
            .map_err(|e| IpcError(format!("cannot serve hard resets: {e:?}")))?;
        let confirmations = (mode == OperatorMode::Manual).then(|| {
            let (tx, rx) = channel();
            std::thread::spawn(move || {
                let mut line = String::new();
                while std::io::stdin().read_line(&mut line).is_ok_and(|n| n > 0) {
                    if tx.send(()).is_err() {
                        break;
                    }
                    line.clear();
                }
            });
            rx
        });
        Ok(Operator {
            server,
            mode,
            waiting: VecDeque::new(),
            confirmations,
            served: 0,
        })
    }

    /// Hard resets answered so far.
    pub fn served(&self) -> u64 {
        self.served
    }

    /// Requests waiting for a person.
    pub fn waiting(&self) -> usize {
        self.waiting.len()
    }

    /// Takes new requests and answers what can be answered now. Never blocks.
    pub fn serve(&mut self) -> Result<(), IpcError> {
        while let Some(req) = self
            .server
            .receive()
            .map_err(|e| IpcError(format!("hard-reset request: {e:?}")))?
        {
            if self.mode == OperatorMode::Manual {
                let r = req.payload();
                // Its first request places the world; each later one is a hard reset.
                let why = if r.reason == HardResetRequest::START {
                    "the first placement of its world".to_string()
                } else {
                    format!("its hard reset no. {} since it started", r.count)
                };
                lnt_shared::tell!(
                    "\nactor {} needs a hard reset ({why}). Reset the world, then press Enter.",
                    r.actor
                );
            }
            self.waiting.push_back(req);
        }
        while let Some(front) = self.waiting.front() {
            let ready = match (&self.mode, &self.confirmations) {
                (OperatorMode::Simulator, _) => true,
                (OperatorMode::Manual, Some(rx)) => match rx.try_recv() {
                    Ok(()) => true,
                    Err(TryRecvError::Empty) => false,
                    Err(TryRecvError::Disconnected) => {
                        return Err(IpcError("manual resets: standard input closed".into()));
                    }
                },
                (OperatorMode::Manual, None) => false,
            };
            if !ready {
                break;
            }
            let answer = HardResetResponse {
                actor: front.payload().actor,
                done: 1,
            };
            // An actor that died meanwhile cannot be answered; that is not the operator's failure.
            let _ = front.send_copy(answer);
            self.waiting.pop_front();
            self.served += 1;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2::prelude::*;
    use lnt_shared::ipc::services::{self, Limits};
    use lnt_shared::ipc::{RunName, quiet_logs};

    #[test]
    fn the_simulator_grants_every_request_at_once() {
        quiet_logs();
        let node = NodeBuilder::new().create::<local::Service>().unwrap();
        let run = RunName::new("o-sim").unwrap();
        let factory = services::hard_reset(&node, &run, Limits { max_actors: 2 }).unwrap();
        let mut operator = Operator::new(&factory, OperatorMode::Simulator).unwrap();
        let client = factory.client_builder().create().unwrap();
        let pending = client
            .send_copy(HardResetRequest {
                actor: 1,
                reason: 0,
                count: 0,
            })
            .unwrap();
        operator.serve().unwrap();
        let answer = pending.receive().unwrap().expect("answered in the same serve");
        assert_eq!((answer.payload().actor, answer.payload().done), (1, 1));
        assert_eq!((operator.served(), operator.waiting()), (1, 0));
    }
}
