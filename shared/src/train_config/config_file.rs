//! `train --config FILE`: a configuration file in the sections and keys of a run's
//! `config.toml` (the whole of one, or any part of it) as the starting point of a new run. The
//! `[run]` section, `lnt.mode` and `task.gym_hooks` stand for their flags, because they choose the
//! defaults that every other setting starts from; every other key is a `SECTION.KEY=VALUE`
//! setting, applied before the command line's own `--set`s. A flag given on the command line
//! wins over the file's key for it.

use super::{ConfigError, Overrides, Preset};
use std::path::Path;

/// A configuration file, read and split into what stands for flags and the settings.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ConfigFile {
    /// `run.preset`.
    pub preset: Option<Preset>,
    /// What stands for flags: `run.env`, `run.seed`, `run.steps`, `run.actors`, `lnt.mode` and
    /// `task.gym_hooks` (the other fields stay unset).
    pub flags: Overrides,
    /// Every other key, as `(SECTION.KEY, VALUE)` with the value in TOML.
    settings: Vec<(String, String)>,
}

/// The keys of `[run]` that only say how a run was launched, or what it was called: a new run
/// takes them from its own flags (`--inline`, `--manual-resets`) and its run directory.
const LAUNCH_KEYS: [&str; 3] = ["name", "inline", "manual_resets"];

impl ConfigFile {
    /// Reads and splits the file at `path`.
    pub fn read(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| ConfigError(format!("--config '{}': {e}", path.display())))?;
        Self::parse(&text).map_err(|e| ConfigError(format!("--config '{}': {}", path.display(), e.0)))
    }

    /// Splits a configuration file's text.
    pub fn parse(text: &str) -> Result<Self, ConfigError> {
        let err = |m: String| ConfigError(m);
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            let line = e.span().map_or(1, |s| text[..s.start].lines().count().max(1));
            err(format!("{} (line {line})", e.message()))
        })?;
        let mut file = ConfigFile::default();
        for (section, body) in table {
            let body = body.as_table().ok_or_else(|| {
                err(format!("'{section}' is a key outside every section; the file holds sections such as [lnt] and [reset]"))
            })?;
            for (key, value) in body {
                let name = format!("{section}.{key}");
                let text = || {
                    value
                        .as_str()
                        .map(str::to_string)
                        .ok_or_else(|| err(format!("{name} must be a string")))
                };
                let count = || {
                    value
                        .as_integer()
                        .and_then(|v| u64::try_from(v).ok())
                        .ok_or_else(|| err(format!("{name} must be a non-negative integer")))
                };
                match (section.as_str(), key.as_str()) {
                    ("run", k) if LAUNCH_KEYS.contains(&k) => {}
                    ("run", "env") => file.flags.env = Some(text()?),
                    ("run", "preset") => {
                        file.preset = Some(text()?.parse().map_err(|e| err(format!("{name}: {e}")))?)
                    }
                    ("run", "seed") => file.flags.seed = Some(count()?),
                    ("run", "steps") => file.flags.steps = Some(count()?),
                    ("run", "actors") => file.flags.actors = Some(count()? as usize),
                    ("run", k) => {
                        return Err(err(format!(
                            "unknown key run.{k} (the run section holds name, env, preset, seed, actors, steps, inline and manual_resets)"
                        )));
                    }
                    ("lnt", "mode") => {
                        file.flags.mode = Some(text()?.parse().map_err(|e| err(format!("{name}: {e}")))?)
                    }
                    ("task", "gym_hooks") => file.flags.gym_hooks = Some(text()?),
                    _ => file.settings.push((name, value.to_string())),
                }
            }
        }
        Ok(file)
    }

    /// The file's settings as `SECTION.KEY=VALUE`, without those whose key is in `given` (the
    /// keys of the flags the command line gave).
    pub fn settings_without(&self, given: &[&str]) -> Vec<String> {
        (self.settings.iter())
            .filter(|(k, _)| !given.contains(&k.as_str()))
            .map(|(k, v)| format!("{k}={v}"))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lnt_controller::Mode;

    #[test]
    fn a_file_splits_into_what_stands_for_flags_and_settings() {
        let f = ConfigFile::parse(
            "[run]\nname = \"x\"\nenv = \"cliff_cheetah\"\npreset = \"paper\"\nseed = 7\nactors = 2\nsteps = 1000\ninline = true\n\
             [lnt]\nmode = \"status-quo\"\nq_min = 20.0\n[reset]\ntau = 0.01\n[reset.noise]\nkind = \"ou\"\nsigma = 0.3\n",
        )
        .unwrap();
        assert_eq!(f.flags.env.as_deref(), Some("cliff_cheetah"));
        assert_eq!(
            (f.preset, f.flags.seed, f.flags.actors, f.flags.steps),
            (Some(Preset::Paper), Some(7), Some(2), Some(1000))
        );
        assert_eq!(f.flags.mode, Some(Mode::StatusQuo));
        let all = f.settings_without(&[]);
        assert!(all.contains(&"lnt.q_min=20.0".to_string()), "{all:?}");
        assert!(all.contains(&"reset.tau=0.01".to_string()), "{all:?}");
        let noise = all
            .iter()
            .find(|s| s.starts_with("reset.noise="))
            .expect("a nested table is one setting");
        assert!(
            noise.contains("sigma = 0.3") && noise.contains("kind = \"ou\""),
            "{noise}"
        );
        assert!(
            !f.settings_without(&["lnt.q_min"])
                .iter()
                .any(|s| s.starts_with("lnt.q_min"))
        );
    }

    #[test]
    fn bad_files_are_named() {
        for (text, names) in [
            ("q_min = 3", "outside every section"),
            ("[run]\nspeed = 3", "run.speed"),
            ("[run]\nseed = -1", "run.seed"),
            ("[run]\npreset = \"fast\"", "unknown preset"),
            ("[lnt]\nmode = \"sometimes\"", "lnt.mode"),
            ("[lnt\nq_min = 3", "unclosed table"),
        ] {
            let e = ConfigFile::parse(text).unwrap_err().0;
            assert!(e.contains(names), "{text:?}: {e}");
        }
        let e = ConfigFile::read(Path::new("/nonexistent/lnt.toml"))
            .unwrap_err()
            .0;
        assert!(e.contains("/nonexistent/lnt.toml"), "{e}");
    }
}
