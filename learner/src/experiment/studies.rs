//! The studies of the catalog: options of this implementation for the reset policy, each
//! against the paper's arm of Fig. 6 (LNT, two reset attempts) and run over seeds like a figure.

use super::catalog::{Experiment, Figure, Group, Kind, cell, papers_check, status_quo};

/// The studies of options for the reset policy, each against the paper's arm of Fig. 6 (LNT,
/// two reset attempts), whose runs they share. What each found is in `docs/experiments.md`.
///
/// The option studies ran at `Q_min` 10, every task's default then, and keep it (so they keep
/// their runs); cliff cheetah's default is now 80 (`study-q-min`). The Q_min study names its
/// values, and `study-cheetah-budget` takes Fig. 6's arms as they are. Likewise every study
/// ran cliff cheetah's reset agent at the update rate 1, the default until
/// `study-cheetah-reset-updates` made it 2 there, and keeps it unless it names a rate. And every
/// study ran pusher without the fall check, its default since `study-fall-check`, and keeps the
/// paper's check unless it names `lnt.fall_check`.
pub fn studies() -> Vec<Experiment> {
    const BY_FALL_LATER: &str = "reset actions by the fall critics alone from 20k steps";
    let fig6_lnt = ["--mode", "lnt", "--reset-attempts", "2"];
    let lnt_at = |task, arm: &str, value, q_min: Option<&str>, extra: &[&str]| {
        let mut flags = fig6_lnt.to_vec();
        if let Some(q) = q_min {
            flags.extend(["--q-min", q]);
        }
        let names_rate = extra.iter().any(|f| f.starts_with("reset.update_scale="));
        if task == "cliff_cheetah" && !names_rate {
            flags.extend(["--set", "reset.update_scale=1"]);
        }
        flags.extend_from_slice(extra);
        cell(task, arm, value, &papers_check(task, flags))
    };
    let with = |task, arm: &str, value, extra: &[&str]| lnt_at(task, arm, value, Some("10"), extra);
    // One option's arm beside fig6's LNT and the status quo, on the three tasks of fig6.
    let on_tasks = |tasks: &[&'static str], arm: &str, set: &str| -> Vec<_> {
        tasks
            .iter()
            .copied()
            .flat_map(|task| {
                [
                    with(task, "LNT", None, &[]),
                    with(task, arm, None, &["--set", set]),
                    status_quo(task),
                ]
            })
            .collect()
    };
    let on_fig6_tasks =
        |arm: &str, set: &str| on_tasks(&["cliff_cheetah", "cliff_walker", "pusher"], arm, set);
    let shaping = ["pusher", "cliff_walker"].iter().flat_map(|&task| {
        ["0", "30", "100"].into_iter().map(move |w| {
            let value = w.parse().expect("a number");
            let set = format!("reset.potential_shaping={w}");
            (task, format!("w {w}"), value, set)
        })
    });
    vec![
        Experiment {
            name: "study-shaping",
            title: "Reset potential shaping on pusher and cliff walker (reset.potential_shaping; w 0 is Fig. 6's LNT)",
            claim: "Whether paying the reset agent for each step toward the start makes the reset policy reset (fewer hard resets, fewer irreversible states).",
            figure: Figure::Sweep {
                varied: "reset potential shaping w",
            },
            cells: shaping
                .map(|(task, arm, value, set)| with(task, &arm, Some(value), &["--set", &set]))
                .collect(),
            ..study()
        },
        Experiment {
            name: "study-cheetah-reset",
            title: "Cliff cheetah's reset policy: shaping (w 100) with normalized observations or with more exploration noise",
            claim: "Shaping alone, normalized observations alone and each shaping weight made one seed of three learn to reset; whether two together make every seed learn.",
            cells: vec![
                with("cliff_cheetah", "LNT", None, &[]),
                with(
                    "cliff_cheetah",
                    "w 100, normalized obs",
                    None,
                    &[
                        "--set",
                        "reset.potential_shaping=100",
                        "--set",
                        "reset.normalize_obs=true",
                    ],
                ),
                with(
                    "cliff_cheetah",
                    "w 100, noise sigma 0.4",
                    None,
                    &[
                        "--set",
                        "reset.potential_shaping=100",
                        "--set",
                        "reset.noise.sigma=0.4",
                    ],
                ),
                status_quo("cliff_cheetah"),
            ],
            ..study()
        },
        Experiment {
            name: "study-reset-noise",
            title: "More exploration for the reset agent (OU sigma 0.4, reset.noise.sigma) on cliff cheetah, cliff walker and pusher",
            claim: "On cliff cheetah, shaping with OU sigma 0.4 made the reset policy reset from far away at every seed, but shaping alone made pusher worse; whether the noise alone makes the reset policy reset on all three tasks, without the shaping.",
            cells: on_fig6_tasks("reset noise sigma 0.4", "reset.noise.sigma=0.4"),
            ..study()
        },
        Experiment {
            name: "study-reset-updates",
            title: "The reset agent at the paper's update rate (reset.update_scale 2: an update per env step) on cliff cheetah, cliff walker and pusher",
            claim: "The quick preset gives each agent half an update per env step, half the paper's; on cliff cheetah the reset policy's success fades as the forward policy learns to run; whether a reset agent that updates twice as often keeps up with it.",
            cells: on_fig6_tasks("reset updates x2", "reset.update_scale=2"),
            ..study()
        },
        Experiment {
            name: "study-cheetah-reset-updates",
            title: "Cliff cheetah at its default Q_min 80 with the reset agent at the paper's update rate (reset.update_scale 2)",
            claim: "At Q_min 80 the abort check arms only at 68-90k env steps, when the reset critics first value the start at 80, and most of the hard resets and every pit fall come before; at Q_min 10 a reset agent that updated twice as often reset from far at one seed in three and fell less. Whether at Q_min 80 it arms the check earlier, with fewer hard resets and pit falls before it.",
            cells: vec![
                lnt_at("cliff_cheetah", "LNT, reset updates x1", None, None, &[]),
                lnt_at(
                    "cliff_cheetah",
                    "reset updates x2",
                    None,
                    None,
                    &["--set", "reset.update_scale=2"],
                ),
                status_quo("cliff_cheetah"),
            ],
            ..study()
        },
        Experiment {
            name: "study-reset-success",
            title: "The reset agent learning on reaching S_reset (reset.success_reward: 1 in S_reset, else 0) on cliff cheetah, cliff walker and pusher",
            claim: "With the dense reset rewards a state far from the start is worth what standing still there pays (on cliff cheetah about 13 of the critics' 12 at the attempts' starts, against Q_min 10), so the abort check approves states the reset policy cannot come back from; whether critics that value the discounted time in S_reset make Q_min a horizon that stops the forward policy in time, and the reset policy learn to return.",
            cells: on_fig6_tasks("success reward", "reset.success_reward=true"),
            ..study()
        },
        Experiment {
            name: "study-irreversible-reset",
            title: "No reset reward in irreversible states (task.irreversible_reset_reward 0) on pusher and cliff cheetah",
            claim: "Pusher's reset reward still pays for reaching a fallen puck and keeping still (up to about 0.46 a step), so its reset critics value a fallen puck near the fall like a reachable state, the abort check does not stop the forward policy before it, and LNT knocks the puck off twice as often as the status quo; whether a reset reward of 0 once the state is irreversible (what it is worth to the reset task) makes the check stop the forward policy in time.",
            // Pusher first: the task the claim is about, and the quickest to run. Not cliff
            // walker: fig6's LNT runs there enter no irreversible state, and until one does the
            // option changes nothing (the in-process run would be fig6's, step for step).
            cells: on_tasks(
                &["pusher", "cliff_cheetah"],
                "no reset reward when irreversible",
                "task.irreversible_reset_reward=0.0",
            ),
            ..study()
        },
        Experiment {
            name: "study-irreversible-terminal",
            title: "The reset agent learning irreversible states as absorbing (reset.irreversible_terminal) on pusher and cliff cheetah",
            claim: "Pusher's reset critics value a fallen puck near its start like the start itself (about 50), so no Q_min the start meets stops the push off the table; a reward of 0 there (study-irreversible-reset) did not help, since the critics still bootstrap through the few falls a run makes. Whether critics that learn a fall as the end of the reset task (worth only the step's reward, about 0.5) make the check stop the forward policy before the edge.",
            // Pusher first: the task the claim is about, and the quickest to run. Not cliff
            // walker: fig6's LNT runs there enter no irreversible state, and until one does the
            // option changes nothing (the in-process run would be fig6's, step for step).
            cells: on_tasks(
                &["pusher", "cliff_cheetah"],
                "irreversible terminal",
                "reset.irreversible_terminal=true",
            ),
            ..study()
        },
        Experiment {
            name: "study-reset-prior",
            title: "Randomized prior functions in the reset critics (reset.prior_units 64; prior_scale 50, 10 and 0), and with no reset reward when irreversible, on pusher",
            claim: "The reset critics learn the edge of the table from the few falls a run makes and value the states around it like the reachable ones, so their min approves the pushes that knock the puck off. Whether critics that each carry a fixed random prior (Osband et al. 2018) disagree where the replay holds little, so that the min refuses the unfamiliar actions near the edge before the fall, alone and with a fallen puck worth no reset reward.",
            // Pusher only: the task the claim is about. It made pusher worse on every count, and
            // the other tasks' falls are mostly the reset policy's, which the check never judges.
            // Scale 10 and scale 0 (the 64 units frozen, but no prior in the value) tell the
            // prior's cost to the reset policy from that of the units it takes from training.
            cells: {
                let prior = |scale| ["--set", "reset.prior_units=64", "--set", scale];
                vec![
                    with("pusher", "LNT", None, &[]),
                    with("pusher", "prior, scale 50", None, &prior("reset.prior_scale=50")),
                    with("pusher", "prior, scale 10", None, &prior("reset.prior_scale=10")),
                    with(
                        "pusher",
                        "64 frozen units, no prior (scale 0)",
                        None,
                        &prior("reset.prior_scale=0"),
                    ),
                    with(
                        "pusher",
                        "prior, scale 50, no reset reward when irreversible",
                        None,
                        &[
                            &prior("reset.prior_scale=50")[..],
                            &["--set", "task.irreversible_reset_reward=0.0"],
                        ]
                        .concat(),
                    ),
                    status_quo("pusher"),
                ]
            },
            ..study()
        },
        Experiment {
            name: "study-q-min",
            title: "Q_min with two reset attempts: 10 (Fig. 6's LNT), 40 and 80 on cliff cheetah, 10 and 40 on cliff walker and pusher",
            claim: "With the dense reset rewards standing still pays 0.1 a step anywhere, so Q_min 10 approves every state where the cheetah could stand still; with one reset attempt (Fig. 7) Q_min 80 kept the forward policy near the start, but its forward episodes fell to a few steps once the check armed. Whether with Fig. 6's two attempts a higher Q_min gives a fifth of the status quo's hard resets, its eval and half its irreversible states while the forward policy still acts, on each task.",
            figure: Figure::Sweep { varied: "Q_min" },
            cells: [
                ("cliff_cheetah", &["10", "40", "80"][..]),
                ("cliff_walker", &["10", "40"][..]),
                ("pusher", &["10", "40"][..]),
            ]
            .into_iter()
            .flat_map(|(task, q_mins)| {
                q_mins
                    .iter()
                    .map(move |&q| {
                        let value = q.parse().expect("a number");
                        lnt_at(task, &format!("Q_min {q}"), Some(value), Some(q), &[])
                    })
                    .chain([status_quo(task)])
            })
            .collect(),
            ..study()
        },
        Experiment {
            name: "study-cheetah-budget",
            title: "Cliff cheetah's Fig. 6 arms at twice the budget (300k env steps)",
            claim: "The paper's cheetah learned to run backwards only after about 200k steps (App. E), beyond fig6's 150k; whether with 300k the reset policy starts to reset and the hard resets per 10k steps fall late in the run. And whether a looser check (Q_min 40, which study-q-min measured at 150k and the reset agent's update rate 1) lets the forward policy run far enough to keep learning, at the hard resets and pit falls the issue allows.",
            steps: Some(300_000),
            cells: vec![
                cell("cliff_cheetah", "LNT", None, &fig6_lnt),
                cell(
                    "cliff_cheetah",
                    "LNT, Q_min 40",
                    None,
                    &[&fig6_lnt[..], &["--q-min", "40"]].concat(),
                ),
                status_quo("cliff_cheetah"),
            ],
            ..study()
        },
        Experiment {
            name: "study-pusher-budget",
            title: "Pusher's Fig. 6 arms, and LNT with one reset attempt (Fig. 8's N = 1), at more than three times the budget (200k env steps)",
            claim: "At fig6's 60k steps pusher's reset policy resets mostly from where an abort stopped the forward policy, and its hard resets per 10k steps do not fall over the run; the paper's budgets were about 1M steps. Whether with 200k the reset policy learns to bring the puck back from where forward episodes end, the hard resets per 10k fall late in the run, and the forward reward and the pucks off the table come nearer the status quo's; and with one reset attempt (the paper's §6.4: 64% fewer hard resets than the status quo), whose forward episodes begin from a hard reset whenever the attempt fails.",
            steps: Some(200_000),
            cells: vec![
                cell("pusher", "LNT", None, &papers_check("pusher", fig6_lnt.to_vec())),
                cell(
                    "pusher",
                    "LNT, one attempt",
                    None,
                    &papers_check("pusher", vec!["--mode", "lnt"]),
                ),
                status_quo("pusher"),
            ],
            ..study()
        },
        Experiment {
            name: "study-reset-goals",
            title: "A reset agent conditioned on the puck's target, with hindsight relabeling (reset.goal_relabel 0.5 and 0.8), on pusher",
            claim: "Fig. 6's pusher resets seldom work where a forward episode ended away from the start (its resets succeed mostly from where an abort stopped the forward policy), and the reset critics learn a return to the start only from the few pushes that ended there. Whether a reset agent that also learns to bring the puck to wherever a later step of the replay took it (Andrychowicz et al. 2017), acting toward the start, resets more often, with fewer hard resets over the run and fewer pucks off the table.",
            // Pusher only: the one task with a reset target (the puck's position) today.
            cells: vec![
                with("pusher", "LNT", None, &[]),
                with(
                    "pusher",
                    "relabel 0.5",
                    None,
                    &["--set", "reset.goal_relabel=0.5"],
                ),
                with(
                    "pusher",
                    "relabel 0.8",
                    None,
                    &["--set", "reset.goal_relabel=0.8"],
                ),
                status_quo("pusher"),
            ],
            ..study()
        },
        Experiment {
            name: "study-reset-check",
            title: "The check judging the reset policy's actions too (lnt.reset_check), alone and with no reset reward when irreversible, on pusher",
            claim: "In their first 20k forward steps LNT's forward policy knocks pusher's puck off as often as the status quo's (and after them more often at three seeds of five), and the reset policy's own falls, which the check never judges, come on top. Whether refusing the reset actions that the reset critics value below Q_min, with a hard reset at once in place of the fall, cuts the reset policy's falls, alone (its critics value a fallen puck near the start like the start) and with critics that value a fallen puck at 0 (task.irreversible_reset_reward 0, which halved the forward policy's falls at two seeds of three).",
            // Pusher only: the task whose falls are counted against the status quo's; the two arms
            // without the check are fig6's LNT and study-irreversible-reset's, whose runs it shares.
            cells: {
                let check = ["--set", "lnt.reset_check=true"];
                let irr0 = ["--set", "task.irreversible_reset_reward=0.0"];
                vec![
                    with("pusher", "LNT", None, &[]),
                    with("pusher", "reset check", None, &check),
                    // After the storm of refusals that the check of reset actions met when it
                    // armed (8-15k steps) in the arm above.
                    with(
                        "pusher",
                        "reset check from 20k steps",
                        None,
                        &[&check[..], &["--set", "lnt.reset_check_grace_steps=20000"]].concat(),
                    ),
                    with("pusher", "no reset reward when irreversible", None, &irr0),
                    with(
                        "pusher",
                        "reset check, no reset reward when irreversible",
                        None,
                        &[&check[..], &irr0[..]].concat(),
                    ),
                    status_quo("pusher"),
                ]
            },
            ..study()
        },
        Experiment {
            name: "study-fall-check",
            title: "A check by critics of their own that learn the falls (lnt.fall_check), alone and judging the reset policy's actions too, on pusher; the reset actions judged by the fall critics alone (lnt.reset_check_by), on the cliff tasks too",
            claim: "The reset critics value a fallen puck near the start like the start, so the paper's check refuses neither policy's pushes off the table, and every change of the reset reward that valued a fall lower made the reset policy worse. Whether a second ensemble that learns only the falls (-1 on entering an irreversible state, as its end; 0 elsewhere), asked beside the reset critics, cuts the forward policy's falls while the reset policy keeps the paper's reward, and with lnt.reset_check the reset policy's falls too, each refused reset action a hard reset. And whether with the fall critics alone judging the reset actions (lnt.reset_check_by = fall) from 20k steps the check keeps its pusher figures on cliff cheetah, where the reset critics, judging reset actions at Q_min 80, refuse them in a storm of hard resets when they arm, and on cliff walker.",
            // Every arm on pusher, the task whose falls the reset critics do not refuse; the arm
            // without it is fig6's LNT, whose runs it shares.
            cells: {
                // Each arm spells out the check's settings from the paper's check (pusher's
                // default is now this study's arm with the fall critics alone from 20k steps).
                let fall = [
                    "--set",
                    "lnt.reset_check=false",
                    "--set",
                    "lnt.reset_check_by=both",
                    "--set",
                    "lnt.reset_check_grace_steps=0",
                    "--set",
                    "lnt.fall_check=true",
                    "--set",
                    "lnt.fall_q_min=-0.5",
                ];
                let by_fall = [
                    &fall[..],
                    &[
                        "--set",
                        "lnt.reset_check=true",
                        "--set",
                        "lnt.reset_check_by=fall",
                    ],
                ]
                .concat();
                let by_fall_later = [&by_fall[..], &["--set", "lnt.reset_check_grace_steps=20000"]].concat();
                vec![
                    with("pusher", "LNT", None, &[]),
                    with("pusher", "fall check", None, &fall),
                    with(
                        "pusher",
                        "fall check of reset actions too",
                        None,
                        &[&fall[..], &["--set", "lnt.reset_check=true"]].concat(),
                    ),
                    // After the storm of reset refusals in the arm above's first 12k steps, while
                    // the fall critics generalize from their first falls.
                    with(
                        "pusher",
                        "fall check of reset actions from 20k steps",
                        None,
                        &[
                            &fall[..],
                            &[
                                "--set",
                                "lnt.reset_check=true",
                                "--set",
                                "lnt.reset_check_grace_steps=20000",
                            ],
                        ]
                        .concat(),
                    ),
                    with(
                        "pusher",
                        "reset actions by the fall critics alone",
                        None,
                        &by_fall,
                    ),
                    status_quo("pusher"),
                ]
                .into_iter()
                // On the cliff tasks beside their fig6 cells (today's defaults: cliff
                // cheetah's Q_min 80 and reset update rate 2), then on pusher: the reset
                // actions by the fall critics alone from 20k steps. (The arm with both
                // ensembles from 20k steps, stopped on cliff cheetah in a storm of hard resets
                // when the reset critics armed, is in docs/results.md.)
                .chain(["cliff_cheetah", "cliff_walker"].into_iter().flat_map(|task| {
                    [
                        cell(task, "LNT", None, &fig6_lnt),
                        cell(
                            task,
                            BY_FALL_LATER,
                            None,
                            &[&fig6_lnt[..], &by_fall_later].concat(),
                        ),
                        status_quo(task),
                    ]
                }))
                .chain([with("pusher", BY_FALL_LATER, None, &by_fall_later)])
                .collect()
            },
            ..study()
        },
        Experiment {
            name: "study-fall-q-min",
            title: "The fall check's threshold on pusher: lnt.fall_q_min -0.2 (the default since), -0.5 and -0.8",
            claim: "With pusher's default fall check (its reset check by the fall critics alone from 20k steps) the pucks off the table fell from 25 to 10 in median over 5 seeds, but at one seed the fall critics refused the reset policy's first actions from 20k to 30k steps in a storm of hard resets (409 against 117-171). Whether a threshold that refuses only a nearer fall (-0.8: within about 22 steps at gamma 0.99) keeps the falls down without the storm, and whether one that refuses a farther fall (-0.2: about 160 steps) cuts the falls of the first steps further.",
            // Five seeds, as fig6's pusher cells (whose runs the default and the status quo are).
            seeds: 5,
            cells: ["-0.2", "-0.5", "-0.8"]
                .into_iter()
                .map(|q| {
                    let set = format!("lnt.fall_q_min={q}");
                    cell(
                        "pusher",
                        &format!("fall_q_min {q}"),
                        None,
                        &[&fig6_lnt[..], &["--set", &set]].concat(),
                    )
                })
                .chain([status_quo("pusher")])
                .collect(),
            ..study()
        },
        Experiment {
            name: "study-reset-ensemble",
            title: "Each reset critic on its own minibatch (reset.per_critic_batches), on cliff cheetah and pusher",
            claim: "On cliff cheetah the min of the 5 reset critics overestimated the reset return fivefold where the resets failed; whether critics that learn from different minibatches differ enough for their min to stop the forward policy where the reset policy cannot return.",
            cells: on_tasks(
                &["cliff_cheetah", "pusher"],
                "own minibatches",
                "reset.per_critic_batches=true",
            ),
            ..study()
        },
    ]
    .into_iter()
    .chain(super::pusher_studies::pusher_check_studies())
    .collect()
}

/// What every study shares: training runs over 3 seeds, drawn as curves unless it says.
pub(super) fn study() -> Experiment {
    Experiment {
        name: "",
        title: "",
        claim: "",
        kind: Kind::Train,
        figure: Figure::Curves,
        seeds: 3,
        group: Group::Study,
        steps: None,
        cells: Vec::new(),
    }
}
