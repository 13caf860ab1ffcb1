//! `--set SECTION.KEY=VALUE`: settings applied to a resolved configuration by their path in its
//! TOML, each read back and checked.

use super::{ConfigError, TrainConfig};
use lnt_controller::LntConfig;
use serde::Deserialize;

impl TrainConfig {
    /// Applies `key=value` settings (`lnt.q_min=20`, `reset.tau=0.005`, `learner.cadence="active"`):
    /// the value is TOML (a bare word is taken as a string), the key a path into the sections of
    /// this configuration. The result is checked; an unknown key or a wrong type is named.
    pub fn with_settings(&self, settings: &[String]) -> Result<Self, ConfigError> {
        self.with_settings_from(settings, "--set")
    }

    /// [`Self::with_settings`] for settings from `origin`, which the errors name (`--set`, or a
    /// configuration file).
    pub fn with_settings_from(&self, settings: &[String], origin: &str) -> Result<Self, ConfigError> {
        self.with_settings_text(settings, origin).map_err(ConfigError)
    }

    fn with_settings_text(&self, settings: &[String], origin: &str) -> Result<Self, String> {
        let mut value = toml::Value::try_from(self).map_err(|e| e.to_string())?;
        let mut config = self.clone();
        for s in settings {
            let (key, raw) = s
                .split_once('=')
                .ok_or_else(|| format!("{origin} '{s}' is not KEY=VALUE"))?;
            let key = key.trim();
            if let Some(field) = key.strip_prefix("run.").filter(|f| *f != "name") {
                // The run section follows the flags, and other defaults follow it (the preset's
                // values, the task's episode length, the evaluation cadence).
                let flag = field.replace('_', "-");
                return Err(format!(
                    "{origin} {key}: the run section is set by its flags (--{flag}), not by --set"
                ));
            }
            let parsed: toml::Value = toml::from_str::<toml::Table>(&format!("v = {raw}"))
                .map(|mut t| t.remove("v").expect("the key just written"))
                .unwrap_or_else(|_| toml::Value::String(raw.to_string()));
            let mut at = &mut value;
            let parts: Vec<&str> = key.split('.').collect();
            for (i, part) in parts.iter().enumerate() {
                let table = at
                    .as_table_mut()
                    .ok_or_else(|| format!("{origin} {key}: '{part}' is not inside a section"))?;
                if i + 1 == parts.len() {
                    if table.get(*part).is_some_and(toml::Value::is_table) && !parsed.is_table() {
                        return Err(format!(
                            "{origin} {key}: '{key}' is a section; set one of its keys, as {key}.KEY=VALUE"
                        ));
                    }
                    // An unknown key is refused when the sections are read back.
                    table.insert((*part).to_string(), parsed.clone());
                    break;
                }
                at = table
                    .get_mut(*part)
                    .ok_or_else(|| format!("{origin} {key}: no section '{part}'"))?;
            }
            // Read back after each setting, so that a wrong type or an unknown key is named.
            config = TrainConfig::deserialize(value.clone())
                .map_err(|e: toml::de::Error| format!("{origin} {s}: {}", e.message()))?;
        }
        let named: Vec<&str> = settings
            .iter()
            .filter_map(|s| s.split_once('=').map(|(k, _)| k.trim()))
            .collect();
        config.follow_switches(self, &named);
        config.validate_text()?;
        Ok(config)
    }

    /// Where the settings turn off a switch of the abort check that `before` had on (the fall
    /// check of pusher's quick preset, or its reset check), the settings that only serve it and
    /// that were not `named` return to their defaults: `lnt.fall_check=false` alone gives the
    /// paper's check, not a reset check left judging by critics that are gone.
    fn follow_switches(&mut self, before: &TrainConfig, named: &[&str]) {
        let off = LntConfig::default();
        let unnamed = |key: &str| !named.contains(&key);
        let l = &mut self.lnt;
        let fall_off = before.lnt.fall_check && !l.fall_check;
        // Each field named here returns to its default unless the settings name it.
        macro_rules! back_to_default_unless_named {
            ($($field:ident),*) => {$(
                if unnamed(concat!("lnt.", stringify!($field))) {
                    l.$field = off.$field;
                }
            )*};
        }
        if fall_off {
            back_to_default_unless_named!(
                reset_check,
                fall_q_min,
                fall_critics,
                fall_arming,
                fall_gamma,
                fall_rule,
                fall_backup_draws,
                fall_updates,
                fall_backup,
                reset_actor_fall_weight,
                reset_actor_fall_hinge
            );
        }
        if fall_off || (before.lnt.reset_check && !l.reset_check) {
            back_to_default_unless_named!(
                reset_check_by,
                reset_refusal,
                reset_refusal_record,
                reset_fall_margin,
                reset_fall_q_min,
                reset_check_in_reset_region,
                reset_check_grace_steps
            );
        }
    }
}
