//! `lnt-evaluator eval`: the evaluator as a process of its own. From a checkpoint it evaluates
//! the saved forward policy once; with `--live` it follows a running learner's snapshots and
//! evaluates each new one. Either way it prints one JSON line per evaluation.

use crate::protocol::{Evaluator, TracedStep};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ipc;
use lnt_controller::Phase;
use lnt_nn::snapshot::SnapshotLayout;
use lnt_seeding as seeding;
use lnt_shared::checkpoint::Checkpoint;
use lnt_shared::cli::{Failure, say};
use lnt_shared::ipc::messages::SnapshotHeader;
use lnt_shared::ipc::{RunName, is_alive, node, quiet_logs, services};
use lnt_shared::train_config::{EvalPolicy, TrainConfig};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Flags of `deploy/lnt eval`: what to evaluate is --checkpoint or --live, one of the two.
#[derive(clap::Args, Debug, Clone)]
#[command(group(clap::ArgGroup::new("policy").required(true).args(["checkpoint", "live"])))]
pub struct Args {
    /// A checkpoint directory, or a run directory holding one (`RUN_DIR/checkpoint`).
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// Follow the running learner of this run directory and evaluate each new snapshot.
    #[arg(long, value_name = "RUN_DIR")]
    pub live: Option<PathBuf>,
    /// Env steps of one evaluation (the paper's protocol: a hard reset every episode length,
    /// average forward reward per step) [default: the run's eval_steps].
    #[arg(long)]
    pub steps: Option<u64>,
    /// Seed of the evaluation's start states [default: the run's evaluator stream].
    #[arg(long)]
    pub seed: Option<u64>,
    /// With --live: stop after this many evaluations (default: when the learner ends).
    #[arg(long)]
    pub evaluations: Option<u64>,
    /// With --checkpoint: write every step of the evaluation to this new CSV file (episode, t,
    /// reward_forward, irreversible, the observation the action was taken in, the action).
    #[arg(long, value_name = "FILE.csv")]
    pub trace: Option<PathBuf>,
    /// With --checkpoint: write every step of the reset evaluation to this new CSV file
    /// (attempt, phase, t, reward_reset, irreversible, observation, action): the forward
    /// episodes and the reset attempts from where they ended.
    #[arg(long, value_name = "FILE.csv")]
    pub trace_resets: Option<PathBuf>,
}

/// `lnt-evaluator eval`.
pub fn run(args: &Args) -> Result<(), Failure> {
    if let Some(steps) = args.steps
        && steps == 0
    {
        return Err(Failure::Input("--steps must be at least 1".into()));
    }
    if args.checkpoint.is_some() && args.evaluations.is_some() {
        return Err(Failure::Input(
            "--evaluations counts the snapshots of --live; a checkpoint is evaluated once".into(),
        ));
    }
    if args.live.is_some() && (args.trace.is_some() || args.trace_resets.is_some()) {
        return Err(Failure::Input(
            "--trace and --trace-resets record the one evaluation of --checkpoint, not those of --live"
                .into(),
        ));
    }
    match (&args.checkpoint, &args.live) {
        (Some(path), _) => from_checkpoint(args, path),
        (None, Some(run_dir)) => live(args, run_dir),
        (None, None) => Err(Failure::Input("give --checkpoint DIR or --live RUN_DIR".into())),
    }
}

fn evaluator(config: &TrainConfig, layout: &SnapshotLayout, args: &Args) -> Result<Evaluator, Failure> {
    let steps = args.steps.unwrap_or(config.learner.eval_steps);
    let seed = args
        .seed
        .unwrap_or_else(|| seeding::derive(config.run.seed, &["evaluator"], 0));
    Evaluator::of_run(config, layout, steps, seed).map_err(Failure::Input)
}

fn layout_of(config: &TrainConfig) -> Result<SnapshotLayout, Failure> {
    let env = config.make_env()?;
    let (obs, act) = (env.observation_space().size(), env.action_space().size());
    Ok(config.snapshot_layout(obs, act))
}

fn from_checkpoint(args: &Args, path: &std::path::Path) -> Result<(), Failure> {
    let checkpoint = Checkpoint::open(path)?;
    let config = &checkpoint.manifest.config;
    let layout = layout_of(config)?;
    let snapshot = checkpoint.snapshot(layout.hash(), layout.floats())?;
    let mut evaluator = evaluator(config, &layout, args)?;
    if args.trace_resets.is_some() && !evaluator.has_reset_evaluation() {
        return Err(Failure::Input(
            "--trace-resets: this run has no reset evaluation (it does not train both agents, or learner.reset_eval_attempts is 0)".into(),
        ));
    }
    let actor = evaluator.actor_of(&layout, &snapshot);
    let mut e = match &args.trace {
        None => evaluator.evaluate(actor).map_err(Failure::Input)?,
        Some(file) => {
            let reward = match evaluator.policy() {
                EvalPolicy::Forward => "reward_forward",
                EvalPolicy::Reset => "reward_reset",
            };
            let mut trace = Trace::create(
                file,
                &["episode", "t", reward],
                layout.forward.dims.obs,
                layout.forward.dims.act,
            )?;
            let e = evaluator
                .evaluate_observed(actor, |step| trace.write(None, step))
                .map_err(Failure::Input)?;
            trace.finish()?;
            e
        }
    };
    e.resets = match &args.trace_resets {
        None => evaluator.evaluate_resets(&snapshot, |_, _| {}),
        Some(file) => {
            let (obs, act) = (layout.reset.dims.obs, layout.reset.dims.act);
            let mut trace = Trace::create(file, &["attempt", "phase", "t", "reward_reset"], obs, act)?;
            let e = evaluator.evaluate_resets(&snapshot, |phase, step| {
                let name = match phase {
                    Phase::Forward => "forward",
                    Phase::Reset => "reset",
                };
                trace.write(Some(name), step);
            });
            trace.finish()?;
            e
        }
    }
    .map_err(Failure::Input)?;

    let line = serde_json::json!({
        "checkpoint": checkpoint.dir.display().to_string(),
        "env": config.run.env,
        "trained_env_steps": checkpoint.manifest.env_steps,
        "snapshot_version": checkpoint.manifest.snapshot_version,
        "steps": e.steps,
        "episodes": e.episodes,
        "reward_per_step": e.reward_per_step,
        "irreversible_steps": e.irreversible_steps,
        "safe_reward_per_step": e.safe_reward_per_step,
        "resets": e.resets,
    });
    say(&format!("{line}\n"));
    Ok(())
}

/// The CSV file of `--trace`: a header, then a line per step; the first write error is kept.
struct Trace {
    path: PathBuf,
    out: std::io::BufWriter<std::fs::File>,
    failed: Option<std::io::Error>,
}

impl Trace {
    /// Creates `path`, which must not exist (a trace never replaces a file).
    /// Its columns: `leading` (the last of them names the reward), `irreversible`, the
    /// observation, the action.
    fn create(path: &std::path::Path, leading: &[&str], obs: usize, act: usize) -> Result<Self, Failure> {
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(path)
            .map_err(|e| {
                Failure::Input(if e.kind() == std::io::ErrorKind::AlreadyExists {
                    format!(
                        "the trace '{}' exists: name a new file (a trace replaces none)",
                        path.display()
                    )
                } else {
                    format!("cannot create the trace '{}': {e}", path.display())
                })
            })?;
        let mut trace = Trace {
            path: path.to_path_buf(),
            out: std::io::BufWriter::new(file),
            failed: None,
        };
        let columns: Vec<String> = leading
            .iter()
            .chain(&["irreversible"])
            .map(|c| c.to_string())
            .chain((0..obs).map(|i| format!("obs{i}")))
            .chain((0..act).map(|i| format!("action{i}")))
            .collect();
        trace.line(&columns.join(","));
        Ok(trace)
    }

    fn line(&mut self, text: &str) {
        use std::io::Write as _;
        if self.failed.is_none()
            && let Err(e) = writeln!(self.out, "{text}")
        {
            self.failed = Some(e);
        }
    }

    /// One step, with the phase's name after the episode where the trace has that column.
    fn write(&mut self, phase: Option<&str>, step: &TracedStep<'_>) {
        use std::fmt::Write as _;
        let phase = phase.map_or_else(String::new, |p| format!("{p},"));
        let mut text = format!(
            "{},{phase}{},{},{}",
            step.episode,
            step.t,
            step.reward,
            u8::from(step.irreversible)
        );
        for v in step.obs.iter().chain(step.action) {
            let _ = write!(text, ",{v}");
        }
        self.line(&text);
    }

    fn finish(mut self) -> Result<(), Failure> {
        use std::io::Write as _;
        let flushed = self.out.flush();
        match self.failed.take().map_or(flushed, Err) {
            Ok(()) => Ok(()),
            Err(e) => Err(Failure::Runtime(format!(
                "cannot write the trace '{}': {e}",
                self.path.display()
            ))),
        }
    }
}

fn live(args: &Args, run_dir: &std::path::Path) -> Result<(), Failure> {
    quiet_logs();
    let config = TrainConfig::load(run_dir)?;
    let layout = layout_of(&config)?;
    let run = RunName::new(&config.run.name)?;
    let node = node::<ipc::Service>(&run, "evaluator")?;
    let factory = services::snapshot(&node, &run, config.limits())?;
    let subscriber: Subscriber<ipc::Service, [f32], SnapshotHeader> =
        factory
            .subscriber_builder()
            .create()
            .map_err(|e| Failure::Runtime(format!("cannot subscribe to snapshots: {e:?}")))?;
    let mut evaluator = evaluator(&config, &layout, args)?;
    let gone = || {
        Failure::Runtime(format!(
            "no learner of the run in '{}' is running (it has ended or not yet started); evaluate its checkpoint with --checkpoint {}",
            run_dir.display(),
            run_dir.display()
        ))
    };
    if !is_alive::<ipc::Service>(&run, "learner") {
        return Err(gone());
    }
    let (mut done, mut params, mut last_alive_check) = (0u64, vec![0.0f32; layout.floats()], Instant::now());
    loop {
        let mut latest = None;
        while let Some(sample) = subscriber
            .receive()
            .map_err(|e| Failure::Runtime(format!("cannot receive a snapshot: {e:?}")))?
        {
            let h = *sample.user_header();
            if h.layout_hash != layout.hash() || sample.payload().len() != layout.floats() {
                return Err(Failure::Input(format!(
                    "snapshot {} has layout {:016x} with {} parameters, the run's configuration implies {:016x} with {}",
                    h.version,
                    h.layout_hash,
                    sample.payload().len(),
                    layout.hash(),
                    layout.floats()
                )));
            }
            params.copy_from_slice(sample.payload());
            latest = Some(h);
        }
        if let Some(h) = latest {
            let e = evaluator
                .evaluate_snapshot(&layout, &params)
                .map_err(Failure::Input)?;
            let line = serde_json::json!({
                "snapshot_version": h.version,
                "trained_env_steps": h.env_steps,
                "learner_updates": h.learner_updates,
                "steps": e.steps,
                "reward_per_step": e.reward_per_step,
                "irreversible_steps": e.irreversible_steps,
                "safe_reward_per_step": e.safe_reward_per_step,
                "resets": e.resets,
            });
            say(&format!("{line}\n"));
            done += 1;
            if args.evaluations.is_some_and(|n| done >= n) {
                return Ok(());
            }
        }
        if last_alive_check.elapsed() > Duration::from_secs(2) {
            last_alive_check = Instant::now();
            if !is_alive::<ipc::Service>(&run, "learner") {
                return if done > 0 { Ok(()) } else { Err(gone()) };
            }
        }
        if lnt_shared::ipc::wait(&node, Duration::from_millis(20)).is_err() {
            return Ok(());
        }
    }
}
