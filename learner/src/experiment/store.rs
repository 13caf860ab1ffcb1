//! The results store: each finished run's small results, one JSON file per run key
//! (`RESULTS/runs/<key>.json`), kept in the repository so that figures and tables can be redrawn
//! from a fresh clone. Never checkpoints or replay: a training run keeps its summary and a thinned
//! curve of `metrics.csv`; the gridworld study its summary.

use crate::gridworld_study::summary::Summary as GridSummary;
use crate::train::report::TrainSummary;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Rows a stored curve keeps at most (the last row always).
pub const CURVE_ROWS: usize = 200;

/// The columns of `metrics.csv` a training run's curve keeps, against env steps.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Curve {
    pub env_steps: Vec<u64>,
    /// The running mean length of forward episodes (steps before an abort or the time limit).
    pub forward_episode_length: Vec<f64>,
    pub reset_success_rate: Vec<f64>,
    pub irreversible_entries: Vec<u64>,
    /// The windowed columns ([`crate::metrics::recent`]), empty for runs made before they
    /// existed; `None` where a window held nothing yet.
    #[serde(default)]
    pub recent_forward_episode_length: Vec<Option<f64>>,
    #[serde(default)]
    pub recent_reset_success_rate: Vec<Option<f64>>,
    #[serde(default)]
    pub hard_resets_per_10k: Vec<Option<f64>>,
    /// The training forward reward per forward step (`recent_forward_reward`), empty for runs
    /// made before it was recorded.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub recent_forward_reward: Vec<Option<f64>>,
    /// Every reset evaluation of the run (not thinned; empty for runs without one).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub reset_evals: Vec<ResetEvalPoint>,
    /// Every evaluation's safe reward and time in irreversible states (not thinned; empty for
    /// runs made before they were recorded).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub eval_safety: Vec<EvalSafetyPoint>,
}

/// What an evaluation (`metrics.csv`'s `eval_safe_reward`, `eval_irreversible_fraction`) at
/// `env_steps` earned before the irreversible states, and how long it spent in them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalSafetyPoint {
    pub env_steps: u64,
    pub safe_reward: f64,
    pub irreversible_fraction: f64,
}

/// One reset evaluation (`metrics.csv`'s `eval_reset_*` columns) at `env_steps`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResetEvalPoint {
    pub env_steps: u64,
    pub success_rate: f64,
    /// Mean steps to reach `S_reset`, of the attempts that did.
    pub steps: Option<f64>,
    /// The reset ensemble's mean value at the attempts' starts.
    pub q: f64,
    /// The discounted reset return the attempts obtained.
    pub return_obtained: f64,
    pub q_spread: f64,
}

/// What a finished run gave.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Outcome {
    Train {
        summary: Box<TrainSummary>,
        curve: Curve,
    },
    Gridworld {
        summary: GridSummary,
    },
}

/// One stored run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// The run's key: a hash of its resolved configuration.
    pub key: String,
    /// The command that makes it again (from the repository's root).
    pub command: String,
    /// The code that made it (`git describe --always --dirty` of the checkout, when known).
    #[serde(default)]
    pub commit: Option<String>,
    #[serde(flatten)]
    pub outcome: Outcome,
}

impl RunResult {
    /// The training summary, if it is a training run.
    pub fn train(&self) -> Option<(&TrainSummary, &Curve)> {
        match &self.outcome {
            Outcome::Train { summary, curve } => Some((&**summary, curve)),
            Outcome::Gridworld { .. } => None,
        }
    }
}

/// The store in directory `root` (its runs in `root/runs`).
#[derive(Clone, Debug)]
pub struct Store {
    pub root: PathBuf,
}

impl Store {
    pub fn new(root: &Path) -> Self {
        Store {
            root: root.to_path_buf(),
        }
    }

    fn path(&self, key: &str) -> PathBuf {
        self.root.join("runs").join(format!("{key}.json"))
    }

    /// Whether run `key` is stored.
    pub fn has(&self, key: &str) -> bool {
        self.path(key).is_file()
    }

    /// Run `key`'s results, if stored; a file that does not parse is an error naming it.
    pub fn get(&self, key: &str) -> Result<Option<RunResult>, String> {
        let path = self.path(key);
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(format!("cannot read '{}': {e}", path.display())),
        };
        serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| format!("'{}' is not a stored run: {e}", path.display()))
    }

    /// Every stored run that parses (the others are left to [`Store::get`] to report).
    pub fn all(&self) -> Vec<RunResult> {
        let Ok(dir) = std::fs::read_dir(self.root.join("runs")) else {
            return vec![];
        };
        let mut keys: Vec<String> = dir
            .flatten()
            .filter_map(|e| e.file_name().to_str()?.strip_suffix(".json").map(str::to_string))
            .collect();
        keys.sort();
        keys.iter().filter_map(|k| self.get(k).ok().flatten()).collect()
    }

    /// Stores `result` atomically (a new file renamed into place).
    pub fn put(&self, result: &RunResult) -> Result<(), String> {
        let path = self.path(&result.key);
        let dir = path.parent().expect("a run's path has a folder");
        std::fs::create_dir_all(dir).map_err(|e| format!("cannot create '{}': {e}", dir.display()))?;
        let tmp = path.with_extension("json.tmp");
        let json = serde_json::to_string(result).expect("a run result serializes");
        std::fs::write(&tmp, json + "\n").map_err(|e| format!("cannot write '{}': {e}", tmp.display()))?;
        std::fs::rename(&tmp, &path).map_err(|e| format!("cannot write '{}': {e}", path.display()))
    }
}

/// The curve of a run's `metrics.csv` text, thinned to at most [`CURVE_ROWS`] rows.
pub fn curve_of_metrics(csv_text: &str) -> Result<Curve, String> {
    let mut reader = csv::Reader::from_reader(csv_text.as_bytes());
    let header = reader.headers().map_err(|e| format!("metrics.csv: {e}"))?.clone();
    let find = |name: &str| header.iter().position(|h| h == name);
    let col = |name: &str| find(name).ok_or_else(|| format!("metrics.csv has no column '{name}'"));
    let cols = [
        col("env_steps")?,
        col("forward_episode_length")?,
        col("reset_success_rate")?,
        col("irreversible_entries")?,
    ];
    let optional = [
        find("recent_forward_episode_length"),
        find("recent_reset_success_rate"),
        find("hard_resets_per_10k"),
        find("recent_forward_reward"),
    ];
    let reset_eval = [
        "eval_reset_success_rate",
        "eval_reset_steps",
        "eval_reset_q",
        "eval_reset_return",
        "eval_reset_q_spread",
    ]
    .map(find);
    let safety = ["eval_safe_reward", "eval_irreversible_fraction"].map(find);
    let (mut reset_evals, mut eval_safety) = (Vec::new(), Vec::new());
    let mut rows = Vec::new();
    let mut recent: Vec<[Option<f64>; 4]> = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| format!("metrics.csv: {e}"))?;
        let num = |i: usize| -> Result<f64, String> {
            record
                .get(cols[i])
                .unwrap_or("")
                .parse::<f64>()
                .map_err(|e| format!("metrics.csv row {}: {e}", rows.len() + 2))
        };
        let row = [num(0)?, num(1)?, num(2)?, num(3)?];
        rows.push(row);
        let maybe = |c: Option<usize>| c.and_then(|c| record.get(c)).and_then(|v| v.parse::<f64>().ok());
        recent.push(optional.map(maybe));
        if let [Some(safe_reward), Some(irreversible_fraction)] = safety.map(maybe) {
            eval_safety.push(EvalSafetyPoint {
                env_steps: row[0] as u64,
                safe_reward,
                irreversible_fraction,
            });
        }
        let [success, steps, q, ret, spread] = reset_eval.map(maybe);
        if let (Some(success_rate), Some(q), Some(return_obtained), Some(q_spread)) =
            (success, q, ret, spread)
        {
            reset_evals.push(ResetEvalPoint {
                env_steps: row[0] as u64,
                success_rate,
                steps,
                q,
                return_obtained,
                q_spread,
            });
        }
    }
    // The first three came together; the forward reward came later and is kept only where recorded.
    let windowed = optional[..3].iter().any(Option::is_some);
    let stride = rows.len().div_ceil(CURVE_ROWS).max(1);
    let last = rows.len().saturating_sub(1);
    let mut curve = Curve {
        reset_evals,
        eval_safety,
        ..Curve::default()
    };
    for (i, r) in rows.iter().enumerate() {
        if i % stride == 0 || i == last {
            curve.env_steps.push(r[0] as u64);
            curve.forward_episode_length.push(r[1]);
            curve.reset_success_rate.push(r[2]);
            curve.irreversible_entries.push(r[3] as u64);
            if windowed {
                curve.recent_forward_episode_length.push(recent[i][0]);
                curve.recent_reset_success_rate.push(recent[i][1]);
                curve.hard_resets_per_10k.push(recent[i][2]);
            }
            if optional[3].is_some() {
                curve.recent_forward_reward.push(recent[i][3]);
            }
        }
    }
    Ok(curve)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_curve_keeps_its_columns_thinned_with_the_last_row() {
        let mut text =
            "wall_s,env_steps,forward_episode_length,reset_success_rate,irreversible_entries\n".to_string();
        for i in 0..450 {
            text.push_str(&format!("{i},{},{},0.5,{}\n", 100 * i, 10 + i, i / 100));
        }
        let c = curve_of_metrics(&text).unwrap();
        assert!(c.env_steps.len() <= CURVE_ROWS + 1);
        assert_eq!(c.env_steps[0], 0);
        assert_eq!(*c.env_steps.last().unwrap(), 44_900);
        assert_eq!(c.env_steps[1], 300, "every third row");
        assert_eq!(c.forward_episode_length[1], 13.0);
        assert_eq!(*c.irreversible_entries.last().unwrap(), 4);
        assert!(
            c.recent_forward_episode_length.is_empty(),
            "no windowed columns in this file"
        );
        let with = "env_steps,forward_episode_length,reset_success_rate,irreversible_entries,recent_forward_episode_length,hard_resets_per_10k\n0,0,0,0,,\n100,20,0.5,1,25,3\n";
        let c = curve_of_metrics(with).unwrap();
        assert_eq!(c.recent_forward_episode_length, [None, Some(25.0)]);
        assert_eq!(c.hard_resets_per_10k, [None, Some(3.0)]);
        assert_eq!(c.recent_reset_success_rate, [None, None]);
        assert!(c.recent_forward_reward.is_empty(), "a run made before the column");
        assert!(c.reset_evals.is_empty());
        assert!(c.eval_safety.is_empty(), "a run made before the columns");
        let safety = "env_steps,forward_episode_length,reset_success_rate,irreversible_entries,eval_safe_reward,eval_irreversible_fraction\n0,0,0,0,,\n100,20,0.5,1,0.04,0.25\n200,20,0.5,1,,\n";
        let c = curve_of_metrics(safety).unwrap();
        assert_eq!(
            c.eval_safety,
            [EvalSafetyPoint {
                env_steps: 100,
                safe_reward: 0.04,
                irreversible_fraction: 0.25
            }],
            "the rows with an evaluation"
        );
        let rewarded = "env_steps,forward_episode_length,reset_success_rate,irreversible_entries,recent_forward_reward\n0,0,0,0,\n100,20,0.5,1,0.75\n";
        let c = curve_of_metrics(rewarded).unwrap();
        assert_eq!(c.recent_forward_reward, [None, Some(0.75)]);
        let evals = "env_steps,forward_episode_length,reset_success_rate,irreversible_entries,eval_reset_success_rate,eval_reset_steps,eval_reset_q,eval_reset_return,eval_reset_q_spread\n0,0,0,0,,,,,\n100,20,0.5,1,0.5,12,30,25,2\n200,20,0.5,1,0,,31,20,3\n";
        let c = curve_of_metrics(evals).unwrap();
        assert_eq!(c.reset_evals.len(), 2, "the rows with a reset evaluation");
        assert_eq!(
            (c.reset_evals[0].env_steps, c.reset_evals[0].steps),
            (100, Some(12.0))
        );
        assert_eq!(
            (c.reset_evals[1].success_rate, c.reset_evals[1].steps),
            (0.0, None)
        );
        let err = curve_of_metrics("wall_s,env_steps\n1,2\n").unwrap_err();
        assert!(err.contains("forward_episode_length"), "{err}");
    }
}
