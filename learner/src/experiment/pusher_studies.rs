//! The studies of pusher's default check (the fall check, `lnt.fall_check`): what a refused
//! reset action leads to, how much the reset agent explores under it, and how many reset
//! attempts it is given, and which steps each agent learns from (`study-own-phase`, which asks
//! it on the cliff tasks too). Each against the default's runs, which are fig6's LNT cells.

use super::catalog::{Experiment, cell, status_quo};
use super::studies::study;

/// The studies of pusher's default check. What each found is in `docs/experiments.md`.
pub fn pusher_check_studies() -> Vec<Experiment> {
    let fig6_lnt = ["--mode", "lnt", "--reset-attempts", "2"];
    let reset_policys =
        |more: &[&'static str]| [&fig6_lnt[..], &["--set", "lnt.fall_backup=reset-policy"], more].concat();
    vec![
        Experiment {
            name: "study-refused-reset",
            title: "A refused reset action replaced (lnt.reset_refusal) instead of a hard reset, on pusher: by the fall agent's policy, unjudged from 20k steps or judged by the fall critics from 20k steps and from the start; by the first drawn action the fall critics approve, from 20k steps and from the start; or the attempt ended as a failed one, a hard reset only at the N-th in a row (failed-attempt)",
            claim: "At pusher's default fall check most pucks off the table are the reset policy's (7-10 of 9-13), nearly all in the first 20k env steps, before its actions are judged, and about half its hard resets are refused reset actions; judged from the start, each refusal a hard reset, they stormed (hard resets 217-393). Whether the fall agent's own policy, acting where a reset action is refused (as a recovery policy; checked-fall-policy only where the fall critics approve its action too), saves those hard resets without more falls, and lets the check judge the reset actions from the start without the storm; and whether, where the fall agent's one action is refused too, the first of sixteen actions drawn near the refused one that the fall critics approve (the safest where none is) does so (resampled). And whether a refusal that ends the attempt as a failed one, a hard reset only when N attempts in a row have failed (Algorithm 1's rule; the default hard resets at the first refusal), saves hard resets without taking any refused action (failed-attempt).",
            seeds: 5,
            cells: {
                let refusal = |set: &'static str| [&fig6_lnt[..], &["--set", set]].concat();
                let start = |flags: Vec<&'static str>| {
                    [&flags[..], &["--set", "lnt.reset_check_grace_steps=0"]].concat()
                };
                let from_start = start(refusal("lnt.reset_refusal=checked-fall-policy"));
                let resampled = refusal("lnt.reset_refusal=resampled");
                vec![
                    cell("pusher", "hard reset", None, &fig6_lnt),
                    cell(
                        "pusher",
                        "fall policy from 20k",
                        None,
                        &refusal("lnt.reset_refusal=fall-policy"),
                    ),
                    cell(
                        "pusher",
                        "checked fall policy from 20k",
                        None,
                        &refusal("lnt.reset_refusal=checked-fall-policy"),
                    ),
                    cell("pusher", "checked fall policy from the start", None, &from_start),
                    cell(
                        "pusher",
                        "the same, armed by a safe start",
                        None,
                        &[&from_start[..], &["--set", "lnt.fall_arming=safe-start"]].concat(),
                    ),
                    cell("pusher", "resampled from 20k", None, &resampled),
                    cell(
                        "pusher",
                        "failed attempt from 20k",
                        None,
                        &refusal("lnt.reset_refusal=failed-attempt"),
                    ),
                    cell(
                        "pusher",
                        "resampled from the start",
                        None,
                        &start(resampled.clone()),
                    ),
                    status_quo("pusher"),
                ]
            },
            ..study()
        },
        Experiment {
            name: "study-pusher-reset-noise",
            title: "Less exploration for the reset agent on pusher at its default fall check (reset.noise.sigma 0.1 and 0.05 against the default 0.2)",
            claim: "At pusher's default fall check most pucks off the table are the reset policy's, nearly all in the first 4k env steps, when the fresh reset policy acts mostly by its exploration noise and the fall critics have seen too few falls to refuse them; twice the noise (sigma 0.4, at the paper's check) knocked the puck off more. Whether less noise for the reset agent alone, which the status quo does not have, knocks it off less without costing the reset policy its resets.",
            seeds: 5,
            cells: ["0.2", "0.1", "0.05"]
                .into_iter()
                .map(|sigma| {
                    let set = format!("reset.noise.sigma={sigma}");
                    let flags = match sigma {
                        "0.2" => fig6_lnt.to_vec(),
                        _ => [&fig6_lnt[..], &["--set", &set]].concat(),
                    };
                    cell("pusher", &format!("reset noise sigma {sigma}"), None, &flags)
                })
                .chain([status_quo("pusher")])
                .collect(),
            ..study()
        },
        Experiment {
            name: "study-taught-refusals",
            title: "The reset agent taught the reset actions the check refuses (lnt.reset_refusal_record = zero-terminal) on pusher, its reset check from 20k steps and from the start",
            claim: "At pusher's default fall check the reset agent never learns that its actions were refused: its policy goes on proposing them, and judged from the start the refusals stormed (hard resets 2 020 and 244 at seeds 0 and 1), so the reset check waits 20k steps, and the reset policy's falls before it are most of the pucks off the table. Whether a refused reset action recorded for the reset agent as a zero-reward terminal, as the paper records an aborted forward action for the forward agent, ends the storm and lets the check judge the reset actions from the start with fewer falls.",
            seeds: 5,
            cells: {
                let taught = [
                    &fig6_lnt[..],
                    &["--set", "lnt.reset_refusal_record=zero-terminal"],
                ]
                .concat();
                let from_start = [&taught[..], &["--set", "lnt.reset_check_grace_steps=0"]].concat();
                vec![
                    cell("pusher", "untaught from 20k", None, &fig6_lnt),
                    cell("pusher", "taught from 20k", None, &taught),
                    cell("pusher", "taught from the start", None, &from_start),
                    status_quo("pusher"),
                ]
            },
            ..study()
        },
        Experiment {
            name: "study-fall-margin",
            title: "The fall critics refusing a reset action only beside a clearly safer one (lnt.reset_fall_margin 0.1 and 0.3), the reset check from the start, on pusher",
            claim: "At pusher's default fall check the reset check waits 20k env steps: judged from the start, each refusal a hard reset, the reset actions were refused in a storm (2 020 hard resets at seed 0), the fall critics that had seen a few falls valuing nearly every action near the start, the fall agent's own too, below their threshold; and the reset policy's falls before 20k steps are most of the pucks off the table. Whether critics that refuse a reset action only where they value another (the fall agent's, or one drawn near it) more by a margin, judging from the start, refuse the reset policy's falls without the storm.",
            seeds: 5,
            cells: ["0.1", "0.3"]
                .into_iter()
                .map(|margin| {
                    let set = format!("lnt.reset_fall_margin={margin}");
                    let flags = [
                        &fig6_lnt[..],
                        &["--set", "lnt.reset_check_grace_steps=0", "--set", &set],
                    ]
                    .concat();
                    cell("pusher", &format!("margin {margin} from the start"), None, &flags)
                })
                .chain([
                    cell("pusher", "no margin from 20k", None, &fig6_lnt),
                    status_quo("pusher"),
                ])
                .collect(),
            ..study()
        },
        Experiment {
            name: "study-fall-gamma",
            title: "The reset check from the start on pusher: a shorter horizon for the fall critics (lnt.fall_gamma 0.9 and 0.95 against the reset agent's 0.99), with a safe-start arming, with S_reset unjudged (lnt.reset_check_in_reset_region = false)",
            claim: "At pusher's default fall check, judged from the start, the reset actions were refused in a storm of hard resets (2 020 at seed 0): fall critics that had seen a few falls valued nearly every action near the start below their threshold, the fall agent's own too. Their value is the discounted chance of a fall under the fall agent's policy, untrained at first, at gamma 0.99 (a horizon of about 100 steps, from which most states reach the edge under a poor policy). Whether a shorter horizon, as Recovery RL's safety critics have, values only the falls near in time, so that the reset check can judge from the start without the storm and refuse the reset policy's early falls; whether it goes where the fall critics learn four times as often (they refine sooner what they learned from a few falls), or where they bootstrap from the best of 8 actions (the fall agent's target actor's and 7 uniform draws: the chance of a fall even when avoiding one, not under the untrained fall actor); and whether the storm goes where the reset actions in S_reset, where a hard reset changes little, go unjudged (in a storm an abort near the start begins an attempt in S_reset whose one step is refused and hard reset). And whether the storm costs fewer hard resets where a refusal ends the attempt as a failed one, a hard reset only at the second failure in a row (failed-attempt).",
            seeds: 5,
            cells: {
                // The reset check from the start, with `extra`; `safe` adds the fall critics of
                // gamma 0.9 armed by a safe start.
                let from_start = |extra: &[&'static str]| -> Vec<&'static str> {
                    [&fig6_lnt[..], &["--set", "lnt.reset_check_grace_steps=0"], extra].concat()
                };
                let safe = [
                    "--set",
                    "lnt.fall_gamma=0.9",
                    "--set",
                    "lnt.fall_arming=safe-start",
                ];
                let safe_and = |extra: &[&'static str]| from_start(&[&safe[..], extra].concat());
                let outside = ["--set", "lnt.reset_check_in_reset_region=false"];
                let arms: Vec<(&str, Vec<&str>)> = vec![
                    (
                        "fall gamma 0.9 from the start",
                        from_start(&["--set", "lnt.fall_gamma=0.9"]),
                    ),
                    (
                        "fall gamma 0.95 from the start",
                        from_start(&["--set", "lnt.fall_gamma=0.95"]),
                    ),
                    ("fall gamma 0.9 from the start and a safe start", safe_and(&[])),
                    (
                        "fall gamma 0.9 from the start and a safe start reset threshold -0.4",
                        safe_and(&["--set", "lnt.reset_fall_q_min=-0.4"]),
                    ),
                    (
                        "fall gamma 0.9 from the start and a safe start thresholds -0.1 and -0.4",
                        safe_and(&[
                            "--set",
                            "lnt.fall_q_min=-0.1",
                            "--set",
                            "lnt.reset_fall_q_min=-0.4",
                        ]),
                    ),
                    (
                        "fall gamma 0.9 from the start and a safe start forward threshold -0.1",
                        safe_and(&[
                            "--set",
                            "lnt.fall_q_min=-0.1",
                            "--set",
                            "lnt.reset_fall_q_min=-0.2",
                        ]),
                    ),
                    (
                        "fall gamma 0.9 from the start and a safe start by the mean",
                        safe_and(&["--set", "lnt.fall_rule=mean"]),
                    ),
                    (
                        "fall gamma 0.9 from the start and a safe start by the mean of 5",
                        safe_and(&["--set", "lnt.fall_rule=mean", "--set", "lnt.fall_critics=5"]),
                    ),
                    (
                        "fall gamma 0.9 from the start and a safe start taught",
                        safe_and(&["--set", "lnt.reset_refusal_record=zero-terminal"]),
                    ),
                    (
                        "fall gamma 0.9 from the start and a safe start resampled",
                        safe_and(&["--set", "lnt.reset_refusal=resampled"]),
                    ),
                    (
                        "fall gamma 0.9 from the start and a safe start failed attempt",
                        safe_and(&["--set", "lnt.reset_refusal=failed-attempt"]),
                    ),
                    (
                        "fall gamma 0.9 from the start and a safe start checked resampled",
                        safe_and(&["--set", "lnt.reset_refusal=checked-resampled"]),
                    ),
                    (
                        "fall gamma 0.9 from the start outside S_reset",
                        from_start(&[&["--set", "lnt.fall_gamma=0.9"][..], &outside].concat()),
                    ),
                    (
                        "fall gamma 0.99 from the start outside S_reset",
                        from_start(&outside),
                    ),
                    (
                        "fall gamma 0.9 from the start and a safe start best of 8",
                        safe_and(&["--set", "lnt.fall_backup_draws=8"]),
                    ),
                    (
                        "fall gamma 0.9 from the start and a safe start 4 fall updates",
                        safe_and(&["--set", "lnt.fall_updates=4"]),
                    ),
                    (
                        "fall gamma 0.99 from the start best of 8",
                        from_start(&["--set", "lnt.fall_backup_draws=8"]),
                    ),
                    (
                        "fall gamma 0.9 from 20k",
                        [&fig6_lnt[..], &["--set", "lnt.fall_gamma=0.9"]].concat(),
                    ),
                    ("fall gamma 0.99 from 20k", fig6_lnt.to_vec()),
                ];
                arms.into_iter()
                    .map(|(arm, flags)| cell("pusher", arm, None, &flags))
                    .chain([status_quo("pusher")])
                    .collect()
            },
            ..study()
        },
        Experiment {
            name: "study-pusher-attempts",
            title: "Pusher's default fall check at one, two and four reset attempts (Fig. 8's N, which fig8 measures with the paper's check)",
            claim: "Fig. 8 found on pusher that one reset attempt uses 64% fewer hard resets than the status quo and four another 2.5x fewer; our fig8 measures it with the paper's check (0.45x at one attempt), and pusher's default fall check was chosen at fig6's two attempts. Whether the fall check keeps the hard resets down at one attempt (the paper's and `deploy/lnt train`'s default) and at four, and what it does to the reward and the pucks off the table there; and whether at four attempts a refused reset action counted as a failed attempt (lnt.reset_refusal = failed-attempt) rather than a hard reset keeps the attempts' savings.",
            seeds: 3,
            cells: {
                let attempts = |n: &'static str| vec!["--mode", "lnt", "--reset-attempts", n];
                let failed = [&attempts("4")[..], &["--set", "lnt.reset_refusal=failed-attempt"]].concat();
                ["1", "2", "4"]
                    .into_iter()
                    .map(|n| cell("pusher", &format!("fall check N = {n}"), None, &attempts(n)))
                    .chain([
                        cell("pusher", "fall check N = 4 failed attempt", None, &failed),
                        status_quo("pusher"),
                    ])
                    .collect()
            },
            ..study()
        },
        Experiment {
            name: "study-fall-backup",
            title: "Pusher's fall critics valuing the reset policy's falls (lnt.fall_backup = reset-policy) instead of the fall agent's own policy's: at the default otherwise, with the forward actions judged alone, with the reset actions refused at -0.8, armed by a safe start, and until the reset check starts",
            claim: "At pusher's default fall check most pucks off the table are the reset policy's, in attempts begun where a forward episode ended, while the fall critics value the falls of the fall agent's own policy, which learns to steer clear of them. Whether fall critics that bootstrap from the reset agent's target actor, and so value the chance of a fall once the reset policy takes over (the question the check asks of a forward action, and the policy whose actions the reset check judges), refuse the forward actions that lead to where the reset policy knocks the puck off, for fewer pucks off the table at the default's hard resets and reward; and, since judging the reset actions from 20k steps with them stormed at two seeds of five, the same with the forward actions judged alone or the reset actions refused only at -0.8 (a fall within about 22 steps); and, since those starved the forward policy with aborts where the fall critics held the start itself for lost, each armed by a safe start (lnt.fall_arming = safe-start); and the reset policy's until the reset check starts at 20k steps, the fall agent's after (reset-policy-first).",
            seeds: 5,
            cells: vec![
                cell("pusher", "fall agent's", None, &fig6_lnt),
                cell("pusher", "reset policy's", None, &reset_policys(&[])),
                cell(
                    "pusher",
                    "reset policy's forward actions only",
                    None,
                    &reset_policys(&["--set", "lnt.reset_check=false"]),
                ),
                cell(
                    "pusher",
                    "reset policy's reset actions at -0.8",
                    None,
                    &reset_policys(&["--set", "lnt.reset_fall_q_min=-0.8"]),
                ),
                cell(
                    "pusher",
                    "reset policy's until 20k",
                    None,
                    &[&fig6_lnt[..], &["--set", "lnt.fall_backup=reset-policy-first"]].concat(),
                ),
                cell(
                    "pusher",
                    "reset policy's armed by a safe start",
                    None,
                    &reset_policys(&["--set", "lnt.fall_arming=safe-start"]),
                ),
                cell(
                    "pusher",
                    "reset policy's forward actions only armed by a safe start",
                    None,
                    &reset_policys(&[
                        "--set",
                        "lnt.reset_check=false",
                        "--set",
                        "lnt.fall_arming=safe-start",
                    ]),
                ),
                status_quo("pusher"),
            ],
            ..study()
        },
        Experiment {
            name: "study-reset-actor-fall",
            title: "Pusher's reset actor steered by the fall critics (lnt.reset_actor_fall_weight): its objective Q_reset + lambda * min Q_fall at lambda 30 and 100, or at 100 a penalty only below the reset check's threshold (lnt.reset_actor_fall_hinge), with the default's reset check from 20k steps",
            claim: "At pusher's default most pucks off the table are the reset policy's, in its first 20k steps, before the fall critics judge its actions; and every check that judged them sooner refused pushes that would not fall, in storms of hard resets, because a refused action is never taken and the data that would correct the refusal never come. Whether a reset actor that learns to keep the fall critics' value up as well as its own (a safety critic's Lagrangian term with a fixed multiplier, as in SQRL; lambda = 1/(1 - gamma) = 100 prices a fall at the whole discounted reset return) pushes the puck off less often from the first falls the critics learn on, with no refusal and so no storm: fewer pucks off the table at the default's hard resets and reward; whether the same as a penalty only where the fall critics' value is below the check's threshold (-0.2), for proposing what the check would refuse, leaves the reset task alone elsewhere.",
            seeds: 5,
            cells: {
                let weighed =
                    |w: &'static str, more: &[&'static str]| [&fig6_lnt[..], &["--set", w], more].concat();
                vec![
                    cell("pusher", "the default", None, &fig6_lnt),
                    cell(
                        "pusher",
                        "reset actor fall weight 30",
                        None,
                        &weighed("lnt.reset_actor_fall_weight=30", &[]),
                    ),
                    cell(
                        "pusher",
                        "reset actor fall weight 100",
                        None,
                        &weighed("lnt.reset_actor_fall_weight=100", &[]),
                    ),
                    cell(
                        "pusher",
                        "reset actor fall weight 100 hinged",
                        None,
                        &weighed(
                            "lnt.reset_actor_fall_weight=100",
                            &["--set", "lnt.reset_actor_fall_hinge=true"],
                        ),
                    ),
                    status_quo("pusher"),
                ]
            },
            ..study()
        },
        Experiment {
            name: "study-pusher-updates",
            title: "Pusher at twice the updates per env step (learner.updates_per_step 1 against the quick preset's 0.5), LNT at its default fall check and the status quo alike",
            claim: "At 60k env steps each of pusher's two pushing skills gets about half the budget, and each learner (the forward agent pushing the puck to the goal, the reset agent pushing it back) began to push in most of its tries only after 15-35k steps of its own (the status quo's forward agent after 20-35k): at fig6's seeds 10-14 LNT's forward policy never learned to push at two seeds, and its reset policy learned to push back at three. Whether twice the updates, for both agents and for the status quo too, brings both skills in sooner, so that LNT's hard resets fall by resets that work and its reward nears the status quo's at the same updates.",
            seeds: 5,
            cells: {
                let twice = ["--set", "learner.updates_per_step=1"];
                vec![
                    cell("pusher", "the default", None, &fig6_lnt),
                    cell(
                        "pusher",
                        "updates per step 1",
                        None,
                        &[&fig6_lnt[..], &twice].concat(),
                    ),
                    status_quo("pusher"),
                    cell(
                        "pusher",
                        "status quo updates per step 1",
                        None,
                        &[&["--mode", "status-quo"][..], &twice].concat(),
                    ),
                ]
            },
            ..study()
        },
        Experiment {
            name: "study-abort-grace",
            title: "Pusher's check of the forward actions from 10k and 20k env steps (lnt.abort_grace_steps) instead of the start, at the default fall check otherwise",
            claim: "At pusher's default fall check the forward episodes collapse to 0-20 steps from about 7k to 20-25k env steps, each ended by an early abort, mostly the fall critics', while the status quo's forward policy spends those steps learning to push (after 25-35k of its own steps at every seed); at 60k LNT's forward policy learned to push at three seeds of seven, its reward elsewhere the tip held at the puck, and its reset policy learned to push the puck back only where the forward policy had pushed it away. Whether a check of the forward actions that starts later, once the critics have learned from more steps, lets the forward policy learn to push, and the reset policy after it, for a reward nearer the status quo's and fewer hard resets, at the cost of the forward policy's own falls before the check starts.",
            seeds: 5,
            cells: ["10000", "20000"]
                .into_iter()
                .map(|grace| {
                    let set = format!("lnt.abort_grace_steps={grace}");
                    let flags = [&fig6_lnt[..], &["--set", &set]].concat();
                    cell("pusher", &format!("check from {}k", &grace[..2]), None, &flags)
                })
                .chain([
                    cell("pusher", "check from the start", None, &fig6_lnt),
                    status_quo("pusher"),
                ])
                .collect(),
            ..study()
        },
        Experiment {
            name: "study-hard-reset-rule",
            title: "Pusher's reset attempts back to back (lnt.hard_reset_rule = back-to-back: N attempts in a row, then a hard reset) against Algorithm 1's interleaved attempts (a forward episode from wherever a failed attempt stopped before the next), at N = 2 and 4",
            claim: "At pusher's default (N = 2, interleaved) 26-33% of the forward steps begin where a failed reset attempt left the puck, pushed away, and LNT's forward policy learned to push within its ~30k steps at three seeds of seven; at one attempt, where every forward episode begins after a hard reset or a reset that worked, it learned at five of five. Whether attempts back to back, so that every forward episode begins from the start distribution or S_reset as at N = 1, let the forward policy learn to push as at N = 1 and the reset policy a second try from where its first stopped, for the reward of N = 1 and fewer hard resets than it, and what they cost in hard resets against the interleaved rule, which counts a forward episode between two failed attempts as no hard reset.",
            seeds: 5,
            cells: {
                let rule = |n: &'static str| {
                    vec![
                        "--mode",
                        "lnt",
                        "--reset-attempts",
                        n,
                        "--set",
                        "lnt.hard_reset_rule=back-to-back",
                    ]
                };
                vec![
                    cell("pusher", "interleaved N = 2", None, &fig6_lnt),
                    cell("pusher", "back to back N = 2", None, &rule("2")),
                    cell("pusher", "back to back N = 4", None, &rule("4")),
                    status_quo("pusher"),
                ]
            },
            ..study()
        },
        Experiment {
            name: "study-own-phase",
            title: "The agents each learning from its own phase's steps alone (forward.own_phase_only, reset.own_phase_only) instead of from every step of the shared replay: on pusher at the default fall check, and the reset agent's on cliff cheetah and cliff walker",
            claim: "At pusher's default LNT's forward policy learned to push within its ~30k forward steps at three seeds of seven, the status quo's after 25-35k of its own steps at every seed, with the same updates per env step. LNT's forward agent draws half its minibatches from the reset policy's steps, pushes back toward the start it learns with its own reward, which the status quo's forward agent never sees. Whether a forward agent that learns from the forward episodes alone, as the status quo's does from all of its steps, learns to push as often as the status quo's, for its reward; and whether a reset agent that learns from its own attempts alone, without the forward steps (which the literature on reset-free RL credits with making a reset policy learn), loses resets; at fig6's two attempts and at one, the main job's; and, where the reset agent's own attempts stormed (its refused reset actions, each a hard reset), whether a refusal counted as a failed attempt instead (lnt.reset_refusal = failed-attempt) removes the storms; and, since the reset agent's own attempts made its critics refuse far fewer forward actions (33 against 173 in median), whether the reset critics that never refuse one (Q_min -1000; the fall critics still judge) let the forward policy learn as well. And whether the reset agent on its own attempts does for cliff cheetah and cliff walker what it did for pusher's forward policy (at N = 2, fig6's arm), where the reset critics, which then learn from the reset attempts alone, are the check that keeps LNT out of the pit.",
            seeds: 5,
            cells: {
                // The option's flags added to those of an arm at N = 2 (fig6's) or N = 1.
                let with = |base: &[&'static str], set: &[&'static str]| [base, set].concat();
                let one = ["--mode", "lnt", "--reset-attempts", "1"];
                let reset_own = ["--set", "reset.own_phase_only=true"];
                let failed = ["--set", "lnt.reset_refusal=failed-attempt"];
                vec![
                    cell("pusher", "every step", None, &fig6_lnt),
                    cell(
                        "pusher",
                        "forward agent own phase",
                        None,
                        &with(&fig6_lnt, &["--set", "forward.own_phase_only=true"]),
                    ),
                    cell(
                        "pusher",
                        "reset agent own phase",
                        None,
                        &with(&fig6_lnt, &reset_own),
                    ),
                    cell(
                        "pusher",
                        "reset agent own phase, a refusal a failed attempt",
                        None,
                        &with(&with(&fig6_lnt, &reset_own), &failed),
                    ),
                    // The reset critics never refuse a forward action (the fall critics still
                    // do): is the reset agent's own phase good for the forward policy only by
                    // making its critics abort less?
                    cell(
                        "pusher",
                        "every step, no abort by the reset critics",
                        None,
                        &with(&fig6_lnt, &["--q-min", "-1000"]),
                    ),
                    cell("pusher", "every step N = 1", None, &one),
                    cell(
                        "pusher",
                        "reset agent own phase N = 1",
                        None,
                        &with(&one, &reset_own),
                    ),
                    status_quo("pusher"),
                ]
                .into_iter()
                // The reset agent's own attempts on the cliff tasks, beside their fig6 cells.
                .chain(["cliff_cheetah", "cliff_walker"].into_iter().flat_map(|task| {
                    [
                        cell(task, "every step", None, &fig6_lnt),
                        cell(task, "reset agent own phase", None, &with(&fig6_lnt, &reset_own)),
                        status_quo(task),
                    ]
                }))
                .collect()
            },
            ..study()
        },
    ]
}
