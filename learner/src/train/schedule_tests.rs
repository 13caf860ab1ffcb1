use super::*;
use lnt_controller::{Counters, Mode};
use lnt_shared::ipc::messages::{BATCH_LEN, TransitionBatch, TransitionRecord};
use lnt_shared::train_config::{Overrides, Preset};

/// A run with the given mode, ratio, slack and budget; every agent ready after 4 entries.
fn schedule(mode: Mode, cadence: Cadence, utd: f64, slack: u64, steps: u64) -> UpdateSchedule {
    let overrides = Overrides {
        mode: Some(mode),
        steps: Some(steps),
        ..Overrides::default()
    };
    let mut c = TrainConfig::resolve(Preset::Quick, &overrides, "schedule").unwrap();
    for agent in [&mut c.forward, &mut c.reset] {
        (agent.warmup_steps, agent.batch_size) = (4, 2);
    }
    (
        c.learner.cadence,
        c.learner.updates_per_step,
        c.learner.step_slack,
    ) = (cadence, utd, slack);
    UpdateSchedule::new(&c)
}

fn eligible(n: usize) -> Eligible {
    Eligible { forward: n, reset: n }
}

fn actor(env_steps: u64, retired_steps: u64) -> ActorView {
    ActorView {
        counters: Counters {
            forward_steps: env_steps,
            ..Counters::default()
        },
        retired: Counters {
            forward_steps: retired_steps,
            ..Counters::default()
        },
        ..ActorView::default()
    }
}

#[test]
fn no_credit_before_the_warmup_then_the_ratio_for_each_learning_agent() {
    let mut s = schedule(Mode::Lnt, Cadence::Both, 0.5, 1000, 100);
    for n in 1..=3 {
        s.record(Phase::Forward, eligible(n));
    }
    assert_eq!(s.owed(), (0.0, 0.0), "the replay is below max(warmup, batch)");
    for n in 4..=7 {
        s.record(Phase::Forward, eligible(n));
    }
    assert_eq!(
        s.owed(),
        (2.0, 2.0),
        "4 records at 0.5 updates each, for both agents"
    );
    assert!(s.owes(Phase::Forward, eligible(7)) && s.owes(Phase::Reset, eligible(7)));
    s.paid(Phase::Forward);
    s.paid(Phase::Forward);
    assert!(!s.owes(Phase::Forward, eligible(7)) && !s.caught_up(eligible(7)));
    s.paid(Phase::Reset);
    s.paid(Phase::Reset);
    assert!(s.caught_up(eligible(7)));
}

#[test]
fn an_agents_update_scale_multiplies_its_credit_and_the_pacing_work() {
    let overrides = Overrides {
        steps: Some(10_000),
        ..Overrides::default()
    };
    let mut c = TrainConfig::resolve(Preset::Quick, &overrides, "schedule").unwrap();
    for agent in [&mut c.forward, &mut c.reset] {
        (agent.warmup_steps, agent.batch_size) = (4, 2);
    }
    c.learner.updates_per_step = 0.5;
    c.reset.update_scale = 2.0;
    let mut s = UpdateSchedule::new(&c);
    for n in 4..=7 {
        s.record(Phase::Forward, eligible(n));
    }
    assert_eq!(s.owed(), (2.0, 4.0), "0.5 and 0.5 × 2 updates a record");
    // The reset agent paces: its 100 owed updates at 1 a step are 100 steps of unpaid work.
    s.set_owed((0.0, 100.0));
    let actors = [actor(100, 0)];
    let slack = c.learner.step_slack;
    assert_eq!(s.control(&actors, false).allowance[0], 100 + slack - 100);
}

#[test]
fn the_reset_agent_counts_only_the_entries_it_may_sample() {
    let mut s = schedule(Mode::Lnt, Cadence::Both, 1.0, 1000, 100);
    // Abort records: the forward agent has 6 entries, the reset agent 3.
    s.record(Phase::Forward, Eligible { forward: 6, reset: 3 });
    assert_eq!(s.owed(), (1.0, 0.0));
    assert!(!s.ready(Phase::Reset, Eligible { forward: 6, reset: 3 }));
}

#[test]
fn the_active_cadence_credits_only_the_agent_that_acted() {
    let mut s = schedule(Mode::Lnt, Cadence::Active, 1.0, 1000, 100);
    s.record(Phase::Forward, eligible(10));
    s.record(Phase::Reset, eligible(11));
    s.record(Phase::Reset, eligible(12));
    assert_eq!(s.owed(), (1.0, 2.0));
}

#[test]
fn without_lnt_the_reset_agent_never_learns_and_the_forward_agent_paces() {
    for mode in [Mode::StatusQuo, Mode::ForwardOnly] {
        let mut s = schedule(mode, Cadence::Both, 1.0, 1000, 100);
        s.record(Phase::Reset, eligible(10));
        assert_eq!(s.owed(), (1.0, 0.0));
        assert!(!s.learns(Phase::Reset) && !s.owes(Phase::Reset, eligible(10)));
        assert_eq!(s.pacing(), Phase::Forward);
    }
    assert_eq!(
        schedule(Mode::Lnt, Cadence::Both, 1.0, 1000, 100).pacing(),
        Phase::Reset
    );
}

#[test]
fn reset_only_trains_the_reset_agent_alone() {
    let overrides = Overrides {
        env: Some("peg_insertion".into()),
        mode: Some(Mode::ResetOnly),
        ..Overrides::default()
    };
    let c = TrainConfig::resolve(Preset::Quick, &overrides, "schedule").unwrap();
    let s = UpdateSchedule::new(&c);
    assert!(s.learns(Phase::Reset) && !s.learns(Phase::Forward));
    assert_eq!(s.pacing(), Phase::Reset);
}

#[test]
fn the_allowance_is_the_work_plus_the_slack_left_by_the_owed_updates_shared_among_running_ranks() {
    let mut s = schedule(Mode::Lnt, Cadence::Both, 0.5, 1000, 10_000);
    let actors = [actor(100, 0), actor(300, 0)];
    let c = s.control(&actors, false);
    assert_eq!(c.state, RunControl::RUN);
    assert_eq!((c.allowance[0], c.allowance[1]), (100 + 500, 300 + 500));
    // 100 owed updates at 0.5 per step are 200 steps of work not yet paid for.
    s.set_owed((0.0, 100.0));
    let c = s.control(&actors, false);
    assert_eq!((c.allowance[0], c.allowance[1]), (100 + 400, 300 + 400));
    // More owed than the slack: no headroom at all.
    s.set_owed((0.0, 600.0));
    assert_eq!(s.control(&actors, false).allowance[0], 100);
    assert_eq!(s.control(&actors, true).state, RunControl::STOP);
}

#[test]
fn a_finished_rank_leaves_its_slack_to_the_others_and_caps_follow_the_share() {
    let s = schedule(Mode::Lnt, Cadence::Both, 1.0, 1000, 1001);
    assert_eq!((s.share(0, 2), s.share(1, 2)), (501, 500));
    // Rank 0 has taken its share (partly in an earlier process); rank 1 runs on.
    let actors = [actor(301, 200), actor(10, 0)];
    let c = s.control(&actors, false);
    assert_eq!((c.env_step_cap[0], c.env_step_cap[1]), (301, 500));
    assert_eq!(
        c.allowance[1],
        10 + 1000,
        "the only running rank gets all the slack"
    );
    assert!(!s.budget_spent(&actors));
    assert!(!s.budget_spent(&[actor(300, 200), actor(501, 0)]));
    assert!(s.budget_spent(&[actor(301, 200), actor(500, 0)]));
    // An actor whose every action is refused ends at MAX_DECISIONS_PER_STEP decisions per step.
    let mut refused = actor(0, 0);
    refused.counters.early_aborts = 501 * RunControl::MAX_DECISIONS_PER_STEP;
    assert!(s.budget_spent(&[refused, actor(500, 0)]));
}

#[test]
fn the_actor_side_obeys_allowance_and_cap() {
    let s = schedule(Mode::Lnt, Cadence::Both, 1.0, 4, 10);
    let c = s.control(&[actor(0, 0)], false);
    assert!(
        c.allows(0, 7, 0, 3) && !c.allows(0, 7, 0, 4),
        "4 decisions of slack"
    );
    assert!(!c.allows(0, 7, 10, 3), "the rank's share is 10 env steps");
    assert!(!c.allows(1, 7, 0, 0), "no such rank");
}

#[test]
fn a_restarted_actor_waits_until_the_learner_has_heard_from_it() {
    let s = schedule(Mode::Lnt, Cadence::Both, 1.0, 4, 10);
    // Process 7 took 6 env steps, then died; the learner has not heard from its successor.
    let mut dead = actor(6, 0);
    dead.incarnation = Some(7);
    let c = s.control(&[dead], false);
    assert!(c.allows(0, 7, 6, 6), "the numbers are process 7's");
    assert!(
        !c.counts(0, 8) && !c.allows(0, 8, 0, 0),
        "process 8 waits: they are not its own"
    );
    // Its first batch (its counts, nothing else) retires process 7's.
    let mut heard = dead;
    heard.take(&TransitionBatch {
        actor: 0,
        incarnation: 8,
        len: 0,
        reserved: 0,
        seq: 0,
        obs_dim: 1,
        act_dim: 1,
        counters: Counters::default(),
        ipc_seconds: 0.0,
        busy_seconds: 0.0,
        records: [TransitionRecord::default(); BATCH_LEN],
    });
    let c = s.control(&[heard], false);
    assert!(c.counts(0, 8), "the numbers are process 8's now");
    assert!(
        c.allows(0, 8, 3, 3) && !c.allows(0, 8, 4, 4),
        "4 env steps of the 10 are left"
    );
    // Before any process was heard from (a fresh or resumed run), any process may go.
    let c = s.control(&[actor(0, 0)], false);
    assert!(c.counts(0, 1) && c.counts(0, 12345));
}

#[test]
fn the_shares_add_up_to_the_budget() {
    for budget in [1, 7, 100, 60_000, 60_001] {
        let s = schedule(Mode::Lnt, Cadence::Both, 1.0, 1000, budget);
        for ranks in 1..=5 {
            let shares: Vec<u64> = (0..ranks).map(|r| s.share(r, ranks)).collect();
            assert_eq!(shares.iter().sum::<u64>(), budget, "{budget} over {ranks}");
            let (lo, hi) = (shares.iter().min().unwrap(), shares.iter().max().unwrap());
            assert!(hi - lo <= 1, "{budget} over {ranks}: {shares:?}");
        }
    }
}
