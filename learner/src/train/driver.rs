//! The one loop of a training run, the same whether the actors are processes of their own or
//! are stepped here, in this thread: serve the hard-reset operator, let the learner poll, let
//! the session do what is due, until the budget is spent and paid for or a signal arrives; then
//! stop the actors, take their last transitions and finish the session.
//!
//! In an in-process run the actors take turns in rank order before each poll, and their hard
//! resets go through the same operator service as an actor process's: while one waits for an
//! answer, it serves the operator itself (`lnt_actor::operator_client::Pump`).

use super::error::TrainError;
use super::learner::Learner;
use super::report::TrainSummary;
use super::session::Session;
use crate::operator::{Operator, SharedOperator};
use iceoryx2::node::Node;
use iceoryx2::service::Service;
use lnt_actor::runner::{Actor, Progress};
use lnt_shared::cli::Failure;
use lnt_shared::ipc::{RunName, is_alive};
use std::cell::RefCell;
use std::time::{Duration, Instant};

/// Decisions an in-process actor takes before the next one gets its turn.
const INLINE_TURN: usize = 64;
/// How long the learner waits for actor processes to send their last transitions and end.
const FAREWELL: Duration = Duration::from_secs(5);

/// The actors of a run.
pub enum Actors<S: Service> {
    /// Processes of their own (the deploy script starts them); the learner only sees whether
    /// they live.
    Processes {
        /// The run, whose actor nodes are `lnt/<run>/actor-<rank>`.
        run: RunName,
        /// How many ranks.
        ranks: usize,
    },
    /// Stepped here, in rank order.
    Inline(Vec<Actor<S>>),
}

impl<S: Service> Actors<S> {
    /// One turn of every in-process actor; the decisions taken.
    fn turn(&mut self) -> Result<usize, Failure> {
        let Actors::Inline(actors) = self else {
            return Ok(0);
        };
        let mut stepped = 0;
        for actor in actors {
            for _ in 0..INLINE_TURN {
                match actor.step()? {
                    Progress::Stepped => stepped += 1,
                    Progress::Waiting | Progress::Stopped => break,
                }
            }
        }
        Ok(stepped)
    }
}

/// Serves the operator, then lets the learner poll. Returns whether either did anything.
fn round<S: Service>(learner: &mut Learner<S>, operator: &RefCell<Operator<S>>) -> Result<bool, TrainError> {
    operator.borrow_mut().serve()?;
    learner.poll()
}

/// How a run ended.
pub struct Ending {
    /// The summary written.
    pub summary: TrainSummary,
    /// A signal stopped it before the budget.
    pub signalled: bool,
    /// A failure while serving that stopped it early, after its checkpoint was saved.
    pub failed: Option<TrainError>,
}

/// Runs the loop to the end. An in-process actor's failure ends the run at once; a failure to
/// take data or to serve the operator (say, the person's terminal closed) ends it after what it
/// has is saved, as a signal does.
pub fn drive<S: Service>(
    node: &Node<S>,
    learner: &mut Learner<S>,
    operator: &SharedOperator<S>,
    mut session: Session,
    mut actors: Actors<S>,
) -> Result<Ending, Failure> {
    let (mut signalled, mut failed, mut idle) = (false, None, 0);
    while !learner.done() {
        if lnt_shared::ipc::wait(&node, Duration::ZERO).is_err() {
            signalled = true;
            break;
        }
        let stepped = actors.turn()?;
        let busy = match round(learner, operator) {
            Ok(busy) => busy,
            Err(e) => {
                failed = Some(e);
                break;
            }
        };
        session.tick(learner)?;
        match &actors {
            Actors::Processes { .. } => {
                if !busy && lnt_shared::ipc::wait(&node, Duration::from_micros(200)).is_err() {
                    signalled = true;
                    break;
                }
            }
            Actors::Inline(_) => {
                // The first rounds connect the actors; after that a round with no step and
                // nothing for the learner would repeat forever.
                idle = if stepped == 0 && !busy { idle + 1 } else { 0 };
                if idle > 3 {
                    let stalled =
                        "the in-process run stalled: no actor may step and the learner has nothing to do";
                    return Err(Failure::Runtime(stalled.into()));
                }
            }
        }
    }
    learner.stop()?;
    // The actors flush their last transitions when told to stop; take them before the end.
    match &mut actors {
        Actors::Inline(actors) => {
            for actor in actors.iter_mut() {
                while actor.step()? != Progress::Stopped {}
                actor.finish()?;
            }
            if failed.is_none()
                && let Err(e) = round(learner, operator)
            {
                failed = Some(e);
            }
        }
        Actors::Processes { run, ranks } => {
            let deadline = Instant::now() + FAREWELL;
            while failed.is_none() && Instant::now() < deadline {
                if let Err(e) = round(learner, operator) {
                    failed = Some(e);
                    break;
                }
                let alive = (0..*ranks).any(|r| is_alive::<S>(run, &format!("actor-{r}")));
                if !alive {
                    if let Err(e) = round(learner, operator) {
                        failed = Some(e);
                    }
                    break;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
        }
    }
    let summary = session.finish(learner, signalled || failed.is_some())?;
    Ok(Ending {
        summary,
        signalled,
        failed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::operator::OperatorMode;
    use iceoryx2::prelude::local;
    use lnt_controller::Mode;
    use lnt_shared::ipc::{node, quiet_logs, services};
    use lnt_shared::train_config::{Overrides, Preset, TrainConfig};
    use std::rc::Rc;

    #[test]
    fn in_process_hard_resets_go_through_the_operator_service() {
        quiet_logs();
        let overrides = Overrides {
            mode: Some(Mode::StatusQuo),
            steps: Some(700),
            actors: Some(2),
            inline: true,
            ..Overrides::default()
        };
        let config = TrainConfig::resolve(Preset::Quick, &overrides, "driver-operator").unwrap();
        let run = RunName::new(&config.run.name).unwrap();
        let node = Rc::new(node::<local::Service>(&run, "learner").unwrap());
        let factory = services::hard_reset(&*node, &run, config.limits()).unwrap();
        let operator: SharedOperator<local::Service> = Rc::new(RefCell::new(
            Operator::new(&factory, OperatorMode::Simulator).unwrap(),
        ));
        let mut learner = Learner::new(&*node, &config).unwrap();
        let actors = (0..2)
            .map(|rank| {
                let op = operator.clone();
                Actor::new(
                    &node,
                    &config,
                    rank,
                    0,
                    Some(Box::new(move || op.borrow_mut().serve())),
                )
                .unwrap()
            })
            .collect();
        let mut actors = Actors::Inline(actors);
        assert_eq!(
            operator.borrow().served(),
            2,
            "each actor's world is placed through it"
        );
        while !learner.budget_spent() {
            actors.turn().unwrap();
            round(&mut learner, &operator).unwrap();
        }
        learner.stop().unwrap();
        let Actors::Inline(mut actors) = actors else {
            unreachable!()
        };
        for actor in &mut actors {
            while actor.step().unwrap() != Progress::Stopped {}
            actor.finish().unwrap();
        }
        round(&mut learner, &operator).unwrap();
        let hard_resets = learner.counters().hard_resets;
        assert!(
            hard_resets >= 6,
            "the status quo resets after every episode: {hard_resets}"
        );
        // A hard reset after an actor's last env step is not asked for (no one would act there).
        let served = operator.borrow().served();
        assert!(
            (hard_resets.saturating_sub(2)..=hard_resets).contains(&(served - 2)),
            "{served} answered for {hard_resets} hard resets and 2 placements"
        );
    }
}
