//! The paper's gridworld study (§5, Fig. 1–3, App. C): for each abort rule and `Q_min`, N seeds
//! of tabular LNT, each until solved or a cap. Writes `summary.json`, `config.toml`,
//! `early_aborts.png` and `q_min.png` into the run directory.

pub mod experiment;
pub mod plots;
pub mod summary;

use crate::tabular::{ActBy, TabularParams};
use experiment::{RunKey, StudyConfig};
use lnt_controller::{AbortRecord, AbortRule, HardResetRule, LntConfig, Mode};
use lnt_envs::grid_layout::{BUILTIN_LAYOUTS, GridLayout};
use lnt_shared::cli::{Failure, say};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;
use summary::{Entry, LayoutInfo, Summary};

/// Flags of `deploy/lnt gridworld`. The defaults are the settings that reproduce §5.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// A built-in layout (absorbing: Fig. 1; two-goals: Fig. 2) or the path of a layout file
    /// (rows of S start, G goal, A absorbing goal, X absorbing cell, # wall, . free).
    #[arg(long, default_value = "absorbing")]
    pub layout: String,
    /// Q_min values to sweep, comma-separated. Q_reset lies in [0, 1] here.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0,0.1,0.2,0.3,0.4",
        allow_negative_numbers = true
    )]
    pub q_min: Vec<f32>,
    /// Seeds per (abort rule, Q_min); seed i starts from the same tables under every setting.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..))]
    pub seeds: u64,
    /// Abort rules to compare, comma-separated: max (optimistic), mean (realistic), min
    /// (pessimistic), none.
    #[arg(long, value_delimiter = ',', default_value = "max,mean,min")]
    pub abort_rule: Vec<AbortRule>,
    /// The protocol: lnt, status-quo (a hard reset after every forward episode) or forward-only
    /// (never a reset).
    #[arg(long, default_value = "lnt")]
    pub mode: Mode,
    /// Where to write the results [default: runs/gridworld-<layout>-<UTC time>].
    #[arg(long)]
    pub run_dir: Option<PathBuf>,
    /// Replace the results of an earlier study in --run-dir.
    #[arg(long)]
    pub overwrite: bool,
    /// The root seed of every random stream.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Discount γ of both agents.
    #[arg(long, default_value_t = 0.9, allow_negative_numbers = true)]
    pub gamma: f32,
    /// Learning rate of both agents (1.0: the world is deterministic).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub lr: f32,
    /// ε of the forward policy's ε-greedy exploration.
    #[arg(long, default_value_t = 0.8, allow_negative_numbers = true)]
    pub eps_forward: f32,
    /// ε of the reset policy.
    #[arg(long, default_value_t = 0.05, allow_negative_numbers = true)]
    pub eps_reset: f32,
    /// Q-tables per agent (App. F.1: 5).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..))]
    pub ensemble: u64,
    /// How both ensembles score actions when they act: max (optimistic: the most hopeful member,
    /// as UCB over Q-ensembles) or mean.
    #[arg(long, default_value = "max")]
    pub act_by: ActBy,
    /// The forward tables start at U(LO, HI).
    #[arg(long, value_delimiter = ',', num_args = 2, default_value = "0,0.1", allow_negative_numbers = true, value_names = ["LO", "HI"])]
    pub forward_init: Vec<f32>,
    /// The reset tables start at U(LO, HI).
    #[arg(long, value_delimiter = ',', num_args = 2, default_value = "0,1", allow_negative_numbers = true, value_names = ["LO", "HI"])]
    pub reset_init: Vec<f32>,
    /// T_f: the most steps of a forward episode.
    #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u32).range(1..))]
    pub forward_steps: u32,
    /// T_r: the most steps of a reset attempt.
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u32).range(1..))]
    pub reset_steps: u32,
    /// N: failed reset attempts before a hard reset.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    pub reset_attempts: u32,
    /// How the N attempts count: interleaved (the paper's Algorithm 1: forward episodes between
    /// them) or back-to-back.
    #[arg(long, default_value = "interleaved")]
    pub hard_reset_rule: HardResetRule,
    /// What the forward agent learns from an abort: zero-terminal ((s, a) as a zero-reward
    /// terminal) or nothing.
    #[arg(long, default_value = "zero-terminal")]
    pub abort_record: AbortRecord,
    /// Each agent learns only from its own phase's transitions (default: both learn from all).
    #[arg(long)]
    pub no_shared_experience: bool,
    /// Consecutive successful greedy checks that make a run solved.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..))]
    pub solve_streak: u32,
    /// A run stops unsolved after this many env steps.
    #[arg(long, default_value_t = 30_000, value_parser = clap::value_parser!(u64).range(1..))]
    pub max_env_steps: u64,
    /// A run stops unsolved after this many forward decisions, aborted ones included (so a run
    /// whose every first action is aborted still ends).
    #[arg(long, default_value_t = 30_000, value_parser = clap::value_parser!(u64).range(1..))]
    pub max_decisions: u64,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
}

fn input(msg: String) -> Failure {
    Failure::Input(msg)
}

/// Resolves `--layout`: a built-in name, else a file.
pub fn load_layout(arg: &str) -> Result<GridLayout, Failure> {
    if let Some(l) = GridLayout::builtin(arg) {
        return Ok(l);
    }
    let path = Path::new(arg);
    if !path.exists() {
        return Err(input(format!(
            "unknown layout '{arg}': not a built-in layout ({}) and no such file",
            BUILTIN_LAYOUTS.join(", ")
        )));
    }
    let text = std::fs::read_to_string(path).map_err(|e| input(format!("layout file '{arg}': {e}")))?;
    GridLayout::parse(&text).map_err(|e| input(format!("layout file '{arg}': {e}")))
}

fn check_unit(name: &str, v: f32, open_at_zero: bool) -> Result<(), Failure> {
    let ok = v.is_finite() && v <= 1.0 && if open_at_zero { v > 0.0 } else { v >= 0.0 };
    if ok {
        Ok(())
    } else {
        let range = if open_at_zero { "(0, 1]" } else { "[0, 1]" };
        Err(input(format!("--{name} must lie in {range}, got {v}")))
    }
}

fn init_range(name: &str, v: &[f32]) -> Result<(f32, f32), Failure> {
    match v {
        [lo, hi] if lo.is_finite() && hi.is_finite() && lo <= hi => Ok((*lo, *hi)),
        _ => Err(input(format!(
            "--{name} takes LO,HI with finite LO <= HI, got {v:?}"
        ))),
    }
}

/// Checks the flags and builds the study's configuration.
pub fn study_config(args: &Args) -> Result<StudyConfig, Failure> {
    for q in &args.q_min {
        if !q.is_finite() {
            return Err(input(format!("--q-min: {q} is not a finite number")));
        }
    }
    check_unit("gamma", args.gamma, true)?;
    check_unit("lr", args.lr, true)?;
    check_unit("eps-forward", args.eps_forward, false)?;
    check_unit("eps-reset", args.eps_reset, false)?;
    let mut q_mins = args.q_min.clone();
    q_mins.sort_by(f32::total_cmp);
    q_mins.dedup();
    let mut abort_rules: Vec<AbortRule> = Vec::new();
    for r in &args.abort_rule {
        if !abort_rules.contains(r) {
            abort_rules.push(*r);
        }
    }
    let lnt = LntConfig {
        mode: args.mode,
        forward_steps: args.forward_steps,
        reset_steps: args.reset_steps,
        abort_rule: abort_rules.first().copied().unwrap_or(AbortRule::Max),
        q_min: q_mins.first().copied().unwrap_or(0.0),
        // r_r is 1 at the start and 0 elsewhere: S_reset is the start cell for any r_min in [0, 1).
        reset_reward_min: 0.5,
        reset_attempts: args.reset_attempts,
        hard_reset_rule: args.hard_reset_rule,
        abort_record: args.abort_record,
        abort_log_capacity: 0,
        abort_grace_steps: 0,
        // The reset episode ends on reaching the start, so an attempt begun there is over (§5).
        reset_min_steps: 0,
        // The paper's check: no reset check, no fall check.
        ..LntConfig::default()
    };
    lnt.validate()?;
    Ok(StudyConfig {
        abort_rules,
        q_mins,
        seeds: args.seeds,
        lnt,
        agents: TabularParams {
            gamma: args.gamma,
            lr: args.lr,
            eps_forward: args.eps_forward,
            eps_reset: args.eps_reset,
            ensemble: args.ensemble as usize,
            act_by: args.act_by,
            forward_init: init_range("forward-init", &args.forward_init)?,
            reset_init: init_range("reset-init", &args.reset_init)?,
            shared_experience: !args.no_shared_experience,
        },
        solve_streak: args.solve_streak,
        max_env_steps: args.max_env_steps,
        max_decisions: args.max_decisions,
        root_seed: args.seed,
    })
}

fn layout_stem(arg: &str) -> String {
    Path::new(arg)
        .file_stem()
        .map_or_else(|| "layout".into(), |s| s.to_string_lossy().into_owned())
}

/// Prepares the run directory, refusing to replace an earlier study's results unless asked.
fn prepare_run_dir(args: &Args) -> Result<PathBuf, Failure> {
    let dir = args.run_dir.clone().unwrap_or_else(|| {
        PathBuf::from(format!(
            "runs/gridworld-{}-{}",
            layout_stem(&args.layout),
            lnt_shared::cli::utc_stamp()
        ))
    });
    if dir.join("summary.json").exists() && !args.overwrite {
        return Err(input(format!(
            "run directory '{}' already holds a study's summary.json; pass --overwrite to replace it or choose another --run-dir",
            dir.display()
        )));
    }
    std::fs::create_dir_all(&dir)
        .map_err(|e| Failure::Runtime(format!("cannot create run directory '{}': {e}", dir.display())))?;
    Ok(dir)
}

/// Runs every (rule, `Q_min`, seed) of the study, in parallel, and aggregates them in the order
/// of the configuration.
pub fn sweep(layout: &GridLayout, config: &StudyConfig) -> Vec<Entry> {
    let seeds = config.seeds;
    let keys: Vec<RunKey> = config
        .abort_rules
        .iter()
        .flat_map(|&abort_rule| {
            config.q_mins.iter().flat_map(move |&q_min| {
                (0..seeds).map(move |seed| RunKey {
                    abort_rule,
                    q_min,
                    seed,
                })
            })
        })
        .collect();
    let results: Vec<_> = keys
        .par_iter()
        .map(|k| experiment::run(layout, config, *k))
        .collect();
    results
        .chunks(seeds as usize)
        .zip(keys.chunks(seeds as usize))
        .map(|(runs, ks)| Entry::new(ks[0].abort_rule, ks[0].q_min, runs.to_vec(), layout.width))
        .collect()
}

fn write(path: &Path, text: &str) -> Result<(), Failure> {
    std::fs::write(path, text)
        .map_err(|e| Failure::Runtime(format!("cannot write '{}': {e}", path.display())))
}

fn table(s: &Summary) -> String {
    use std::fmt::Write;
    let mut t = String::new();
    let _ = writeln!(
        t,
        "layout {} · mode {} · {} seeds per row",
        s.layout.name, s.mode, s.seeds
    );
    let _ = writeln!(
        t,
        "{:<5} {:>6} {:>12} {:>14} {:>13} {:>7} {:>11}",
        "rule", "Q_min", "hard resets", "steps to solve", "early aborts", "solved", "reversible"
    );
    for e in &s.entries {
        let steps = e
            .steps_to_solve_median
            .map_or_else(|| "-".into(), |v| format!("{v:.0}"));
        let _ = writeln!(
            t,
            "{:<5} {:>6} {:>12} {:>14} {:>13} {:>7.2} {:>11.2}",
            e.abort_rule.name(),
            e.q_min,
            e.hard_resets_median,
            steps,
            e.early_aborts_median,
            e.solved_fraction,
            e.reversible_goal_fraction
        );
    }
    for c in &s.comparison {
        let pct = |v: Option<f64>| v.map_or_else(|| "-".into(), |v| format!("{:+.0}%", 100.0 * v));
        let _ = writeln!(
            t,
            "{}: Q_min {} -> {}: hard resets cut {}, steps to solve {}",
            c.abort_rule,
            c.q_min_from,
            c.q_min_to,
            pct(c.hard_resets_cut).trim_start_matches('+'),
            pct(c.steps_to_solve_growth)
        );
    }
    t
}

/// `deploy/lnt gridworld`: checks the input, runs the sweep, writes the results.
pub fn run(args: &Args) -> Result<(), Failure> {
    let layout = load_layout(&args.layout)?;
    let config = study_config(args)?;
    if args.threads > 0 {
        // More threads than runs would only wait; each run is one job.
        let jobs = config.seeds as usize * config.q_mins.len() * config.abort_rules.len();
        rayon::ThreadPoolBuilder::new()
            .num_threads(args.threads.min(jobs.max(1)))
            .build_global()
            .map_err(|e| Failure::Runtime(format!("cannot start {} threads: {e}", args.threads)))?;
    }
    let dir = prepare_run_dir(args)?;
    let start = Instant::now();
    let entries = sweep(&layout, &config);
    let comparison = summary::compare(&entries, &config.abort_rules);
    let summary = Summary {
        layout: LayoutInfo {
            name: args.layout.clone(),
            rows: layout.to_text().lines().map(String::from).collect(),
        },
        mode: args.mode,
        seeds: args.seeds,
        config,
        entries,
        comparison,
        wall_s: start.elapsed().as_secs_f64(),
    };
    let json = serde_json::to_string_pretty(&summary).map_err(|e| Failure::Runtime(e.to_string()))?;
    write(&dir.join("summary.json"), &json)?;
    let toml = toml::to_string(&summary.config).map_err(|e| Failure::Runtime(e.to_string()))?;
    write(&dir.join("config.toml"), &toml)?;
    say(&table(&summary));
    for (name, drawn) in [
        (
            "early_aborts.png",
            plots::early_aborts(&dir.join("early_aborts.png"), &layout, &summary),
        ),
        ("q_min.png", plots::q_min(&dir.join("q_min.png"), &summary)),
    ] {
        if let Err(e) = drawn {
            lnt_shared::tell!("warning: {name} not drawn: {e}");
        }
    }
    say(&format!(
        "results in {} ({:.1} s)\n",
        dir.display(),
        summary.wall_s
    ));
    Ok(())
}
