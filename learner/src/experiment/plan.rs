//! The runs that experiments need: every cell on every seed made into a command, keyed by what it
//! resolves to (a training run by its resolved configuration, the run name aside), so that two
//! experiments needing the same run share it; and what is known of each run on disk.

use super::catalog::{Experiment, Kind, budget};
use super::store::Store;
use crate::train;
use clap::Parser;
use lnt_controller::Mode;
use lnt_shared::cli::Failure;
use lnt_shared::train_config::TrainConfig;
use std::path::{Path, PathBuf};

/// One run of an experiment grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    /// 16 hex digits: the FNV-1a hash of the resolved configuration.
    pub key: String,
    pub kind: Kind,
    /// The flags of `lnt-learner train` or `lnt-learner gridworld`, the run directory aside.
    pub flags: Vec<String>,
    pub task: String,
    /// The arm of the cell it is planned for (the first experiment's that plans it).
    pub arm: String,
    /// Env steps (training runs; 0 for the gridworld study).
    pub steps: u64,
    /// What it is, for the display: `fig6 cliff_cheetah LNT seed 1`.
    pub label: String,
    /// The experiments that use it.
    pub used_by: Vec<&'static str>,
}

impl Run {
    /// The command that makes the run, as a person would type it from the repository's root.
    pub fn command(&self) -> String {
        let sub = match self.kind {
            Kind::Train => "train",
            Kind::Gridworld => "gridworld",
        };
        format!("deploy/lnt {sub} {}", self.flags.join(" "))
    }
}

/// The FNV-1a 64-bit hash of `text`: stable across builds and machines.
pub fn fnv1a(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

#[derive(Parser)]
struct TrainFlags {
    #[command(flatten)]
    args: train::Args,
}

/// Settings added to the configuration after runs were stored, each with the value that does
/// what the code did before it existed (for a setting that does not change training, such as
/// the reset evaluation's size, its default): a setting at that value is left out of the key,
/// so the stored runs keep their keys. Adding a setting means adding it here.
const KEY_NEUTRAL: &[(&str, &str)] = &[
    ("learner.eval_policy", "\"forward\""),
    ("learner.reset_eval_attempts", "10"),
    ("forward.normalize_obs", "false"),
    ("reset.normalize_obs", "false"),
    ("forward.potential_shaping", "0.0"),
    ("reset.potential_shaping", "0.0"),
    ("forward.update_scale", "1.0"),
    ("reset.update_scale", "1.0"),
    ("forward.success_reward", "false"),
    ("reset.success_reward", "false"),
    ("forward.irreversible_terminal", "false"),
    ("reset.irreversible_terminal", "false"),
    ("forward.prior_units", "0"),
    ("reset.prior_units", "0"),
    ("forward.prior_scale", "0.0"),
    ("reset.prior_scale", "0.0"),
    ("forward.backup_draws", "1"),
    ("reset.backup_draws", "1"),
    ("forward.goal_relabel", "0.0"),
    ("reset.goal_relabel", "0.0"),
    ("forward.own_phase_only", "false"),
    ("reset.own_phase_only", "false"),
    ("lnt.reset_check", "false"),
    ("lnt.reset_check_grace_steps", "0"),
    ("lnt.reset_check_in_reset_region", "true"),
    ("lnt.reset_check_by", "\"both\""),
    ("lnt.reset_refusal", "\"hard-reset\""),
    ("lnt.reset_refusal_record", "\"nothing\""),
    ("lnt.fall_check", "false"),
    ("lnt.fall_q_min", "-0.5"),
    ("lnt.fall_critics", "2"),
    ("lnt.fall_arming", "\"always\""),
    ("lnt.fall_backup", "\"fall-agent\""),
];

/// Settings that do not change what a run learns or measures (how often it writes its
/// checkpoint), hashed at the value they had when the first runs were stored, whatever they are:
/// a new default of one neither starts the stored runs again nor splits them.
const KEY_FIXED: &[(&str, &str)] = &[("learner.checkpoint_every_s", "300")];

/// Settings that only a Leave No Trace run reads (the abort check's threshold), hashed for runs
/// of the other modes at the value they had when the first runs were stored: a per-task default
/// of one does not start a task's status-quo or forward-only runs again.
const KEY_LNT_ONLY: &[(&str, &str)] = &[("lnt.q_min", "10.0")];

/// `section.key = value` lines of a TOML table, nested tables flattened, sorted.
fn flatten(prefix: &str, table: &toml::Table, out: &mut Vec<String>) {
    for (k, v) in table {
        let name = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(t) => flatten(&name, t, out),
            v => out.push(format!("{name} = {v}")),
        }
    }
}

/// The key of a resolved configuration: the hash of its settings, flattened and sorted, without
/// the run name and the settings at their [`KEY_NEUTRAL`] values, the [`KEY_FIXED`] settings (and
/// outside Leave No Trace mode the [`KEY_LNT_ONLY`] ones) at their fixed values.
pub fn config_key(config: &TrainConfig) -> String {
    let table: toml::Table = toml::from_str(&config.to_toml()).expect("a configuration's TOML parses");
    let mut lines = Vec::new();
    flatten("", &table, &mut lines);
    let fixed: Vec<&(&str, &str)> = if config.lnt.mode == Mode::Lnt {
        KEY_FIXED.iter().collect()
    } else {
        KEY_FIXED.iter().chain(KEY_LNT_ONLY).collect()
    };
    for line in &mut lines {
        if let Some((k, v)) = fixed.iter().find(|(k, _)| line.starts_with(&format!("{k} = "))) {
            *line = format!("{k} = {v}");
        }
    }
    lines.retain(|l| {
        !l.starts_with("run.name = ") && !KEY_NEUTRAL.iter().any(|(k, v)| *l == format!("{k} = {v}"))
    });
    lines.sort();
    format!("{:016x}", fnv1a(&lines.join("\n")))
}

/// The key of a training run with `flags`: its resolved configuration's ([`config_key`]).
pub fn train_key(flags: &[String]) -> Result<String, Failure> {
    let parsed =
        TrainFlags::try_parse_from(std::iter::once("train".to_string()).chain(flags.iter().cloned()))
            .map_err(|e| Failure::Input(format!("the experiment's flags {flags:?} do not parse: {e}")))?;
    Ok(config_key(&train::run_dir::resolve_named(
        &parsed.args,
        "experiment",
    )?))
}

/// The runs of `experiments`, with `seeds` and `steps` overriding each experiment's own, in
/// order and without duplicates.
pub fn plan(experiments: &[Experiment], seeds: Option<u64>, steps: Option<u64>) -> Result<Vec<Run>, Failure> {
    let mut runs: Vec<Run> = Vec::new();
    for e in experiments {
        let seeds = seeds.unwrap_or(e.seeds);
        for cell in &e.cells {
            let planned: Vec<Run> = match e.kind {
                Kind::Gridworld => {
                    let mut flags = vec!["--layout".to_string(), cell.task.to_string()];
                    flags.extend(["--seeds".to_string(), seeds.to_string()]);
                    flags.extend(cell.flags.iter().cloned());
                    let key = format!("{:016x}", fnv1a(&format!("gridworld\0{}", flags.join("\0"))));
                    vec![Run {
                        key,
                        kind: e.kind,
                        flags,
                        task: cell.task.to_string(),
                        arm: cell.arm.to_string(),
                        steps: 0,
                        label: format!("{} gridworld {} ({seeds} seeds)", e.name, cell.task),
                        used_by: vec![],
                    }]
                }
                Kind::Train => (0..seeds)
                    .map(|seed| {
                        let steps = steps.or(e.steps).unwrap_or_else(|| budget(cell.task));
                        let mut flags = vec!["--env".to_string(), cell.task.to_string()];
                        flags.extend(cell.flags.iter().cloned());
                        flags.extend([
                            "--steps".into(),
                            steps.to_string(),
                            "--seed".into(),
                            seed.to_string(),
                        ]);
                        flags.push("--inline".into());
                        Ok(Run {
                            key: train_key(&flags)?,
                            kind: e.kind,
                            flags,
                            task: cell.task.to_string(),
                            arm: cell.arm.to_string(),
                            steps,
                            label: format!("{} {} {} seed {seed}", e.name, cell.task, cell.arm),
                            used_by: vec![],
                        })
                    })
                    .collect::<Result<_, Failure>>()?,
            };
            for mut run in planned {
                match runs.iter_mut().find(|r| r.key == run.key) {
                    Some(r) if !r.used_by.contains(&e.name) => r.used_by.push(e.name),
                    Some(_) => {}
                    None => {
                        run.used_by.push(e.name);
                        runs.push(run);
                    }
                }
            }
        }
    }
    Ok(runs)
}

/// Where a run stands.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Status {
    /// Its results are in the store.
    Done,
    /// Finished in its run directory, its results not yet stored.
    Finished,
    /// Interrupted after a checkpoint at about this many env steps: it goes on from there.
    Partial { env_steps: u64 },
    /// Begun without a checkpoint: it starts again.
    Started,
    /// Not begun.
    New,
}

/// The run directory of run `key` under `out`.
pub fn run_dir(out: &Path, key: &str) -> PathBuf {
    out.join("runs").join(key)
}

/// The last `env_steps` of a run's `metrics.csv`, if it has rows.
pub fn last_env_steps(dir: &Path) -> Option<u64> {
    let text = std::fs::read_to_string(dir.join("metrics.csv")).ok()?;
    let mut lines = text.lines();
    let col = lines.next()?.split(',').position(|h| h == "env_steps")?;
    let last = text.lines().rev().find(|l| !l.trim().is_empty())?;
    last.split(',').nth(col)?.parse::<f64>().ok().map(|v| v as u64)
}

/// Whether the run directory holds a finished run's summary.
pub fn finished(dir: &Path) -> bool {
    std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .is_some_and(|v| v.get("interrupted").is_none_or(|i| i == false))
}

/// Where `run` stands, from the store and its run directory under `out`.
pub fn status(run: &Run, store: &Store, out: &Path) -> Status {
    if store.has(&run.key) {
        return Status::Done;
    }
    let dir = run_dir(out, &run.key);
    if finished(&dir) {
        Status::Finished
    } else if run.kind == Kind::Train && dir.join("checkpoint").is_dir() {
        Status::Partial {
            env_steps: last_env_steps(&dir).unwrap_or(0),
        }
    } else if dir.exists() {
        Status::Started
    } else {
        Status::New
    }
}

/// What sets a run's speed besides its task: its mode (one agent learns or two) and its reset
/// ensemble's size, as `MODE/K` from its flags (`lnt/` for the defaults).
pub fn speed_variant(flags: &[String]) -> String {
    let value = |name: &str| flags.windows(2).find(|w| w[0] == name).map(|w| w[1].as_str());
    format!(
        "{}/{}",
        value("--mode").unwrap_or("lnt"),
        value("--ensemble").unwrap_or("")
    )
}

/// Env steps per second to expect on `task`: the median over the stored runs of that task of
/// the same [`speed_variant`], else over the task's, else a typical quick-preset rate.
pub fn expected_rate(task: &str, flags: &[String], stored: &[(String, String, f64)]) -> f64 {
    let variant = speed_variant(flags);
    let pick = |same_variant: bool| {
        let mut v: Vec<f64> = stored
            .iter()
            .filter(|(t, e, _)| t == task && (!same_variant || *e == variant))
            .map(|s| s.2)
            .collect();
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied()
    };
    pick(true).or_else(|| pick(false)).unwrap_or(250.0)
}

#[cfg(test)]
#[path = "plan_tests.rs"]
mod tests;
