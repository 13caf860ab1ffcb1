//! Hard resets go through the operator: before the env samples its initial state, the actor asks
//! the operator (the simulator itself by default; a person with `--manual-resets`) and waits for
//! the answer. The wait never outlives the operator: if it goes away, or the process is told to
//! stop, the actor gives up and says why. In an in-process run the operator lives in the same
//! thread, so the wait serves it (a [`Pump`]) instead of sleeping.

use crate::error::ActorError;
use iceoryx2::node::Node;
use iceoryx2::port::client::Client;
use iceoryx2::service::Service;
use iceoryx2::service::port_factory::request_response::PortFactory;
use lnt_envs::env::{Env, Reset, Space, Step};
use lnt_shared::ipc::messages::{HardResetRequest, HardResetResponse};
use lnt_shared::ipc::{IpcError, RunName, is_alive};
use lnt_shared::profile;
use std::rc::Rc;
use std::time::{Duration, Instant};

/// How long a hard-reset request may stay unconnected before the operator counts as gone.
const OPERATOR_GRACE: Duration = Duration::from_secs(1);

/// How often a wait for the answer asks whether the learner, which hosts the operator, lives: a
/// request to a killed learner can stay connected (nothing removes a dead process's ports).
const LEARNER_CHECK_EVERY: Duration = Duration::from_secs(1);

/// Why a hard-reset request ended without the world reset.
#[derive(Debug)]
pub enum Unanswered {
    /// The process was told to stop (a termination signal) while it waited: a clean end.
    Stopped,
    /// The operator is gone, refused, or could not be reached.
    Failed(ActorError),
}

/// What a wait for the operator's answer does instead of sleeping: serves the operator, when it
/// lives in the waiting thread.
pub type Pump = Box<dyn FnMut() -> Result<(), IpcError>>;

/// A failure of the hard-reset service.
fn failed(what: String) -> Unanswered {
    Unanswered::Failed(ActorError::Ipc(IpcError(what)))
}

/// The operator went away while a request waited.
fn operator_gone() -> Unanswered {
    let why = "no operator left to hard reset the world".to_string();
    Unanswered::Failed(ActorError::LearnerGone(Some(why)))
}

/// Asks the operator for hard resets.
pub struct OperatorClient<S: Service> {
    node: Rc<Node<S>>,
    client: Client<S, HardResetRequest, (), HardResetResponse, ()>,
    rank: u32,
    count: u64,
    pump: Option<Pump>,
    /// The run whose learner process hosts the operator, when it is another process.
    learner: Option<RunName>,
}

impl<S: Service> OperatorClient<S> {
    /// A client for actor `rank`; `pump` serves an operator in this thread while it waits;
    /// `learner` names the run whose learner process hosts the operator (waits end if it dies).
    pub fn new(
        node: Rc<Node<S>>,
        factory: &PortFactory<S, HardResetRequest, (), HardResetResponse, ()>,
        rank: u32,
        pump: Option<Pump>,
        learner: Option<RunName>,
    ) -> Result<Self, IpcError> {
        let client = factory
            .client_builder()
            .create()
            .map_err(|e| IpcError(format!("cannot create the hard-reset client: {e:?}")))?;
        Ok(OperatorClient {
            node,
            client,
            rank,
            count: 0,
            pump,
            learner,
        })
    }

    /// Asks for one hard reset and waits until the operator has done it.
    pub fn request(&mut self, why: u32) -> Result<(), Unanswered> {
        let req = HardResetRequest {
            actor: self.rank,
            reason: why,
            count: self.count,
        };
        let pending = self
            .client
            .send_copy(req)
            .map_err(|e| failed(format!("cannot send a hard-reset request: {e:?}")))?;
        let (mut unconnected_since, mut pumped, mut checked) = (None, 0, Instant::now());
        loop {
            // Asked before the answer is looked for: the operator answers, then lets go of the
            // request, so an answer that came in between is still read below.
            let connected = pending.is_connected();
            let answer = pending
                .receive()
                .map_err(|e| failed(format!("hard-reset answer: {e:?}")))?;
            if let Some(a) = answer {
                if a.payload().done == 1 {
                    self.count += 1;
                    return Ok(());
                }
                return Err(failed("the operator refused the hard reset".into()));
            }
            // A request is not connected until the operator has seen it; only a lasting
            // disconnection means that it is gone.
            if connected {
                unconnected_since = None;
            } else if unconnected_since.get_or_insert_with(Instant::now).elapsed() > OPERATOR_GRACE {
                return Err(operator_gone());
            }
            if let Some(run) = &self.learner
                && checked.elapsed() > LEARNER_CHECK_EVERY
            {
                if !is_alive::<S>(run, "learner") {
                    return Err(operator_gone());
                }
                checked = Instant::now();
            }
            // A pumped operator that can answer at once (the simulator) has answered by the next
            // look; one that waits for a person is looked at every millisecond.
            let pause = match &mut self.pump {
                Some(pump) => {
                    pump().map_err(|e| Unanswered::Failed(e.into()))?;
                    pumped += 1;
                    if pumped == 1 {
                        Duration::ZERO
                    } else {
                        Duration::from_millis(1)
                    }
                }
                None => Duration::from_millis(1),
            };
            if lnt_shared::ipc::wait(&self.node, pause).is_err() {
                return Err(Unanswered::Stopped);
            }
        }
    }
}

/// An env whose resets first go through the operator (when there is one; without, the simulator
/// resets itself unasked, as in an in-process run). If asking fails, the reset still happens (the
/// state must stay valid) and the failure waits in [`OperatedEnv::take_failure`] for the actor's
/// loop, which then stops. A hard reset after the process's last env step is not asked for: no
/// one would act in that world (a person at a real robot is spared it).
pub struct OperatedEnv<E, S: Service> {
    inner: E,
    operator: Option<OperatorClient<S>>,
    placed: bool,
    failure: Option<Unanswered>,
    steps_left: Option<u64>,
}

impl<E, S: Service> OperatedEnv<E, S> {
    /// Wraps `inner`; `None` lets the simulator reset itself.
    pub fn new(inner: E, operator: Option<OperatorClient<S>>) -> Self {
        OperatedEnv {
            inner,
            operator,
            placed: false,
            failure: None,
            steps_left: None,
        }
    }

    /// The env steps this process may still take (unlimited until told).
    pub fn set_steps_left(&mut self, steps: u64) {
        self.steps_left = Some(steps);
    }

    /// The wrapped env.
    pub fn inner(&self) -> &E {
        &self.inner
    }

    /// The wrapped env, mutably.
    pub fn inner_mut(&mut self) -> &mut E {
        &mut self.inner
    }

    /// A request that went unanswered, once.
    pub fn take_failure(&mut self) -> Option<Unanswered> {
        self.failure.take()
    }
}

impl<E: Env, S: Service> Env for OperatedEnv<E, S> {
    type Obs = E::Obs;
    type Action = E::Action;

    fn observation_space(&self) -> &Space {
        self.inner.observation_space()
    }

    fn action_space(&self) -> &Space {
        self.inner.action_space()
    }

    fn reset(&mut self, seed: Option<u64>) -> Reset<E::Obs> {
        let why = if self.placed {
            HardResetRequest::PROTOCOL
        } else {
            HardResetRequest::START
        };
        let needed = !self.placed || self.steps_left != Some(0);
        self.placed = true;
        if needed
            && self.failure.is_none()
            && let Some(operator) = &mut self.operator
            && let Err(e) = operator.request(why)
        {
            self.failure = Some(e);
        }
        let _s = profile::scope("actor", "env reset");
        self.inner.reset(seed)
    }

    fn step(&mut self, action: &E::Action) -> Step<E::Obs> {
        if let Some(left) = &mut self.steps_left {
            *left = left.saturating_sub(1);
        }
        let _s = profile::scope("actor", "env step");
        self.inner.step(action)
    }
}
