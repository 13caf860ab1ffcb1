//! The run directory of `lnt train`: the flags checked and the configuration resolved before
//! anything is written, an earlier run's results refused (or cleared with `--overwrite`), a run to
//! resume read back from its checkpoint.

use super::Args;
use super::report;
use lnt_controller::Mode;
use lnt_seeding as seeding;
use lnt_shared::checkpoint::Checkpoint;
use lnt_shared::cli::{Failure, utc_stamp};
use lnt_shared::train_config::{ConfigFile, Overrides, Preset, TrainConfig};
use std::path::{Path, PathBuf};

pub(super) fn input(m: String) -> Failure {
    Failure::Input(m)
}

pub(super) fn runtime(m: String) -> Failure {
    Failure::Runtime(m)
}

/// A run name from the run directory and this process: unique among the runs on the machine.
fn run_name(dir: &Path) -> String {
    let abs = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
    let h = abs
        .to_string_lossy()
        .bytes()
        .fold(0u64, |h, b| seeding::derive(h, &[], u64::from(b)));
    format!(
        "lnt-{:012x}",
        seeding::derive(h, &["run"], u64::from(std::process::id())) >> 16
    )
}

/// Reads the checkpoint of the run to resume and its configuration (with a new run name and,
/// given `--steps`, a larger budget).
fn prepare_resume(args: &Args) -> Result<(TrainConfig, PathBuf, Option<Checkpoint>), Failure> {
    let dir = args
        .run_dir
        .clone()
        .expect("clap requires --run-dir with --resume");
    let checkpoint = Checkpoint::open(&dir)?;
    let mut config = checkpoint.manifest.config.clone();
    if args.inline && !config.run.inline {
        return Err(input(format!(
            "the run in '{}' was made with actor processes; resume it without --inline",
            dir.display()
        )));
    }
    config.run.name = run_name(&dir);
    if let Some(steps) = args.steps {
        if steps <= checkpoint.manifest.env_steps as i64 {
            return Err(input(format!(
                "--steps {steps} is no more than the {} env steps the checkpoint has already taken",
                checkpoint.manifest.env_steps
            )));
        }
        config.run.steps = steps as u64;
    } else {
        let (f, r) = checkpoint.manifest.owed_updates;
        if checkpoint.manifest.env_steps >= config.run.steps && f < 1.0 && r < 1.0 {
            return Err(input(format!(
                "the run in '{}' has finished its {} env steps and every update they paid for; pass a larger --steps to go on",
                dir.display(),
                config.run.steps
            )));
        }
    }
    config.validate()?;
    let path = dir.join("config.toml");
    std::fs::write(&path, config.to_toml())
        .map_err(|e| runtime(format!("cannot write '{}': {e}", path.display())))?;
    Ok((config, dir, Some(checkpoint)))
}

/// The configuration that the flags of a new run (not `--resume`) resolve to, with run name
/// `name`; checked.
pub fn resolve_named(args: &Args, name: &str) -> Result<TrainConfig, Failure> {
    let steps = match args.steps {
        Some(s) if s <= 0 => {
            return Err(input(format!(
                "--steps must be a positive number of env steps, got {s}"
            )));
        }
        s => s.map(|s| s as u64),
    };
    let file = match &args.config {
        Some(path) => ConfigFile::read(path)?,
        None => ConfigFile::default(),
    };
    // The task, the protocol and the preset choose the defaults a file's settings were resolved
    // from: a file of one with a flag of another would mix the two.
    let choices = [
        ("--env", "run.env", args.env.clone(), file.flags.env.clone()),
        (
            "--mode",
            "lnt.mode",
            args.mode.map(|m| m.to_string()),
            file.flags.mode.map(|m| m.to_string()),
        ),
        (
            "--preset",
            "run.preset",
            args.preset.map(|p| p.to_string()),
            file.preset.map(|p| p.to_string()),
        ),
    ];
    for (flag, key, given, theirs) in choices {
        if let (Some(given), Some(theirs)) = (given, theirs)
            && given != theirs
        {
            return Err(input(format!(
                "{flag} {given} differs from the config file's {key} \"{theirs}\": its settings were resolved for that; drop {flag}, or edit the file"
            )));
        }
    }
    let flagged = Overrides {
        env: args.env.clone(),
        mode: args.mode,
        actors: args.actors,
        steps,
        seed: args.seed,
        q_min: args.q_min,
        ensemble: args.ensemble,
        abort_rule: args.abort_rule,
        reset_attempts: args.reset_attempts,
        inline: args.inline,
        manual_resets: args.manual_resets,
        gym_hooks: args.gym_hooks.clone(),
    };
    // The flags the command line gave win over the file's keys for them.
    let given = flagged.setting_keys();
    let overrides = flagged.or(&file.flags);
    let preset = args.preset.or(file.preset).unwrap_or(Preset::Quick);
    let resolved = TrainConfig::resolve(preset, &overrides, name)?;
    let from_file = match &args.config {
        Some(path) => resolved.with_settings_from(
            &file.settings_without(&given),
            &format!("--config '{}':", path.display()),
        )?,
        None => resolved,
    };
    Ok(from_file.with_settings(&args.settings)?)
}

/// Checks the flags and resolves the configuration; prepares the run directory.
pub fn prepare(args: &Args) -> Result<(TrainConfig, PathBuf, Option<Checkpoint>), Failure> {
    if args.resume {
        return prepare_resume(args);
    }
    // Check everything before touching the disk.
    resolve_named(args, "check")?;
    let dir = args.run_dir.clone().unwrap_or_else(|| {
        let env = args
            .env
            .clone()
            .unwrap_or_else(|| lnt_shared::train_config::DEFAULT_ENV.into());
        let mode = args.mode.unwrap_or(Mode::Lnt);
        // A Gymnasium target may hold ':' and '/' (gym:envs/mine.py:make): one folder name.
        let env: String = env
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        PathBuf::from(format!("runs/train-{env}-{mode}-{}", utc_stamp()))
    });
    if dir.exists() && !dir.is_dir() {
        return Err(input(format!(
            "--run-dir '{}' is a file, not a directory",
            dir.display()
        )));
    }
    let held = RUN_FILES.iter().find(|f| dir.join(f).exists());
    match held {
        Some(f) if !args.overwrite => {
            return Err(input(format!(
                "run directory '{}' already holds a run (its {f}); pass --resume to go on with it, --overwrite to replace it, or choose another --run-dir",
                dir.display()
            )));
        }
        Some(_) => clear_run(&dir).map_err(runtime)?,
        None => {}
    }
    std::fs::create_dir_all(&dir).map_err(|e| runtime(format!("cannot create '{}': {e}", dir.display())))?;
    let config = resolve_named(args, &run_name(&dir))?;
    let path = dir.join("config.toml");
    std::fs::write(&path, config.to_toml())
        .map_err(|e| runtime(format!("cannot write '{}': {e}", path.display())))?;
    Ok((config, dir, None))
}

/// A number of f32's range: clap would read `1e308` as infinity.
pub(super) fn finite_f32(text: &str) -> Result<f32, String> {
    let v: f64 = text.parse().map_err(|e| format!("{e}"))?;
    if v.is_nan() || v.abs() > f64::from(f32::MAX) {
        return Err(format!("{text} is not a finite number of f32's range"));
    }
    Ok(v as f32)
}

/// What a run leaves in its directory (besides `config.toml` and TensorBoard event files),
/// the checkpoint's sides of an interrupted atomic swap included.
const RUN_FILES: [&str; 7] = [
    "summary.json",
    "checkpoint",
    "checkpoint.old",
    "checkpoint.tmp",
    "metrics.csv",
    report::EVAL_PLOT,
    report::HARD_RESET_PLOT,
];

/// Removes an earlier run's results from `dir` (`--overwrite`), so none mixes with the new run's.
fn clear_run(dir: &Path) -> Result<(), String> {
    let fail = |p: &Path, e: std::io::Error| format!("cannot remove '{}': {e}", p.display());
    for f in RUN_FILES {
        let p = dir.join(f);
        let removed = if p.is_dir() {
            std::fs::remove_dir_all(&p)
        } else {
            std::fs::remove_file(&p)
        };
        match removed {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(fail(&p, e)),
            _ => {}
        }
    }
    let entries = std::fs::read_dir(dir).map_err(|e| format!("cannot read '{}': {e}", dir.display()))?;
    for entry in entries.flatten() {
        if entry
            .file_name()
            .to_string_lossy()
            .starts_with("events.out.tfevents.")
        {
            std::fs::remove_file(entry.path()).map_err(|e| fail(&entry.path(), e))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overwriting_clears_every_result_and_keeps_the_rest() {
        let dir = std::env::temp_dir().join(format!("lnt-clear-run-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        for d in ["checkpoint", "checkpoint.old"] {
            std::fs::create_dir_all(dir.join(d)).unwrap();
            std::fs::write(dir.join(d).join("manifest.toml"), "x").unwrap();
        }
        for f in [
            "metrics.csv",
            report::EVAL_PLOT,
            "events.out.tfevents.1.h.2.0",
            "notes.txt",
        ] {
            std::fs::write(dir.join(f), "x").unwrap();
        }
        assert!(RUN_FILES.iter().any(|f| dir.join(f).exists()));
        clear_run(&dir).unwrap();
        assert!(
            RUN_FILES.iter().all(|f| !dir.join(f).exists()),
            "every result is gone"
        );
        assert!(!dir.join("events.out.tfevents.1.h.2.0").exists());
        assert!(dir.join("notes.txt").exists(), "what is not a run's result stays");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
