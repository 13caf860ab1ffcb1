//! The checkpoint benchmark behind `lnt bench checkpoint`: the learner time of a training run's
//! checkpoint when its replay holds `--entries` transitions. A learner of the task (its
//! networks, a replay of that capacity) takes that many records, writes its first checkpoint
//! (everything), then, `--rounds` times, takes a minute's worth of records (`--per-checkpoint`)
//! and writes the next one, as a run does every `learner.checkpoint_every_s`. Prints one JSON
//! line: the first write's seconds, the median and the largest of the later ones, and what they
//! wrote and kept.

use crate::replay::SavedReplay;
use crate::train::checkpointing;
use crate::train::learner::Learner;
use iceoryx2::service::local;
use lnt_seeding as seeding;
use lnt_shared::cli::Failure;
use lnt_shared::ipc::messages::{TransitionRecord, flags};
use lnt_shared::ipc::{RunName, node, quiet_logs};
use lnt_shared::train_config::{Overrides, Preset, TrainConfig};
use rand::Rng as _;
use std::path::PathBuf;
use std::time::Instant;

/// Flags of `bench-checkpoint`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// The task (its observation and action sizes, its networks).
    #[arg(long, default_value = "cliff_cheetah")]
    pub env: String,
    /// The preset whose networks the checkpoint holds.
    #[arg(long, default_value = "quick")]
    pub preset: Preset,
    /// Transitions in the replay (its capacity too).
    #[arg(long, default_value_t = 1_000_000)]
    pub entries: usize,
    /// Transitions taken between two checkpoints (a minute at 300 env steps/s).
    #[arg(long, default_value_t = 18_000)]
    pub per_checkpoint: usize,
    /// Checkpoints after the first (the median is reported).
    #[arg(long, default_value_t = 5)]
    pub rounds: usize,
    /// Where to write (removed at the end) [default: runs/bench-checkpoint].
    #[arg(long)]
    pub dir: Option<PathBuf>,
}

/// `lnt-learner bench-checkpoint`.
pub fn run(args: &Args) -> Result<(), Failure> {
    quiet_logs();
    if args.entries == 0 || args.rounds == 0 {
        return Err(Failure::Input("--entries and --rounds must be at least 1".into()));
    }
    let dir = args
        .dir
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs/bench-checkpoint"));
    if dir.exists() {
        return Err(Failure::Input(format!(
            "'{}' exists; name another --dir (the benchmark removes what it writes)",
            dir.display()
        )));
    }
    let overrides = Overrides {
        env: Some(args.env.clone()),
        inline: true,
        ..Overrides::default()
    };
    let capacity = args.entries.to_string();
    let config = TrainConfig::resolve(args.preset, &overrides, "bench-checkpoint")
        .and_then(|c| {
            c.with_settings(&[
                format!("forward.replay_capacity={capacity}"),
                format!("reset.replay_capacity={capacity}"),
            ])
        })
        .map_err(|e| Failure::Input(e.to_string()))?;
    let run = RunName::new(&config.run.name).map_err(|e| Failure::Runtime(e.to_string()))?;
    let node = node::<local::Service>(&run, "learner").map_err(|e| Failure::Runtime(e.to_string()))?;
    let mut learner = Learner::new(&node, &config).map_err(|e| Failure::Runtime(e.to_string()))?;
    let (obs, act) = learner.replay().dims();
    let mut rng = seeding::rng(0, &["bench-checkpoint"], 0);
    let mut feed = |learner: &mut Learner<local::Service>, n: usize| {
        let mut records = vec![TransitionRecord::default(); 1024];
        let mut left = n;
        while left > 0 {
            let k = left.min(records.len());
            for r in &mut records[..k] {
                r.obs[..obs]
                    .iter_mut()
                    .for_each(|x| *x = rng.random_range(-1.0..1.0));
                r.next_obs[..obs]
                    .iter_mut()
                    .for_each(|x| *x = rng.random_range(-1.0..1.0));
                r.action[..act]
                    .iter_mut()
                    .for_each(|x| *x = rng.random_range(-1.0..1.0));
                (r.reward_forward, r.reward_reset) = (rng.random(), rng.random());
                r.flags = if rng.random_bool(0.5) {
                    flags::RESET_PHASE
                } else {
                    0
                };
            }
            learner.ingest(&records[..k]);
            left -= k;
        }
    };
    std::fs::create_dir_all(&dir)
        .map_err(|e| Failure::Runtime(format!("cannot create '{}': {e}", dir.display())))?;
    feed(&mut learner, args.entries);
    let write = |learner: &Learner<local::Service>, saved: &SavedReplay| {
        let t = Instant::now();
        let out = checkpointing::write(&dir, learner, saved, &[], &[], 0.0)
            .map_err(|e| Failure::Runtime(e.to_string()));
        out.map(|(s, w)| (s, w, t.elapsed().as_secs_f64()))
    };
    let (mut saved, first, first_s) = write(&learner, &SavedReplay::default())?;
    let mut later = Vec::new();
    let mut last = first;
    for _ in 0..args.rounds {
        feed(&mut learner, args.per_checkpoint);
        let (s, w, secs) = write(&learner, &saved)?;
        (saved, last) = (s, w);
        later.push(secs);
    }
    let _ = std::fs::remove_dir_all(&dir);
    later.sort_by(f64::total_cmp);
    let cpu = cpu_model();
    println!(
        "{{\"env\":\"{}\",\"preset\":\"{:?}\",\"entries\":{},\"per_checkpoint\":{},\"first_s\":{first_s:.3},\"first_segments_written\":{},\"first_bytes\":{},\"median_s\":{:.3},\"max_s\":{:.3},\"segments_written\":{},\"segments_kept\":{},\"bytes_written\":{},\"cpu\":\"{cpu}\"}}",
        args.env,
        args.preset,
        args.entries,
        args.per_checkpoint,
        first.written,
        first.bytes,
        later[later.len() / 2],
        later[later.len() - 1],
        last.written,
        last.kept,
        last.bytes
    );
    Ok(())
}

/// The CPU's model name (Linux), for the record of where a figure was measured.
fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().replace('"', "'"))
        })
        .unwrap_or_else(|| "unknown".into())
}
