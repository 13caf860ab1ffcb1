//! What a training run records over time: one [`MetricsRow`] per report, into `metrics.csv` and
//! TensorBoard event files with the same keys.

pub mod recent;
pub mod tensorboard;

use lnt_evaluator::protocol::Evaluation;
use lnt_evaluator::reset_eval::ResetEvaluation;
use serde::Serialize;
use std::fs::File;
use std::path::Path;

/// One report of a training run. `None` fields are empty in the CSV and absent from TensorBoard.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct MetricsRow {
    /// Seconds since the run started.
    pub wall_s: f64,
    /// Env steps of all actors, forward and reset.
    pub env_steps: u64,
    /// Env steps by forward policies.
    pub forward_steps: u64,
    /// Env steps by reset policies.
    pub reset_steps: u64,
    /// Learner updates (of either agent).
    pub learner_updates: u64,
    /// Hard resets so far.
    pub hard_resets: u64,
    /// Early aborts so far.
    pub early_aborts: u64,
    /// Hard resets the episodic learner would have needed for the same forward experience.
    pub status_quo_hard_resets: u64,
    /// Entries into irreversible states so far (ground truth).
    pub irreversible_entries: u64,
    /// The part of them made while the reset policy acted.
    pub irreversible_entries_reset: u64,
    /// The latest evaluation: average forward reward per step.
    pub eval_reward: Option<f64>,
    /// Its reward per step with the steps in irreversible states scored 0
    /// (`Evaluation::safe_reward_per_step`).
    pub eval_safe_reward: Option<f64>,
    /// The fraction of its steps spent in irreversible states.
    pub eval_irreversible_fraction: Option<f64>,
    /// Reset attempts that reached `S_reset`, over all so far.
    pub reset_success_rate: f64,
    /// Mean executed steps of the forward episodes so far.
    pub forward_episode_length: f64,
    /// Mean standard deviation of the reset ensemble's Q over the last sampled batch.
    pub reset_q_spread: Option<f64>,
    /// Env steps per second since the last report.
    pub env_steps_per_s: f64,
    /// Learner updates per second since the last report.
    pub updates_per_s: f64,
    /// Snapshot versions between the policy that acted and the newest, averaged over the
    /// transitions received since the last report.
    pub policy_lag: f64,
    /// Reset attempts that reached `S_reset`, over the last [`recent::ATTEMPTS`].
    pub recent_reset_success_rate: Option<f64>,
    /// Mean env steps of the last [`recent::ATTEMPTS`] reset attempts.
    pub recent_reset_length: Option<f64>,
    /// Mean executed steps of the last [`recent::EPISODES`] forward episodes.
    pub recent_forward_episode_length: Option<f64>,
    /// Hard resets per 10k env steps, over the last [`recent::STEPS`].
    pub hard_resets_per_10k: Option<f64>,
    /// Irreversible entries per 10k env steps, over the last [`recent::STEPS`].
    pub irreversible_per_10k: Option<f64>,
    /// The forward reward per executed forward step in training (exploration noise included),
    /// over the last [`recent::STEPS`] env steps.
    pub recent_forward_reward: Option<f64>,
    /// Reset attempts begun near `S_reset` (reset reward at least half of `r_min`) that
    /// reached it, over all so far.
    pub reset_success_near: Option<f64>,
    /// The same, of the attempts begun far from `S_reset` in a reversible state.
    pub reset_success_far: Option<f64>,
    /// The same, of the attempts begun in an irreversible state.
    pub reset_success_irreversible: Option<f64>,
    /// The same, of the attempts an early abort began.
    pub reset_success_after_abort: Option<f64>,
    /// The latest reset evaluation (`evaluator/src/reset_eval.rs`): the fraction of its
    /// attempts, from where deterministic forward episodes end, that reached `S_reset`.
    pub eval_reset_success_rate: Option<f64>,
    /// Its mean steps to reach `S_reset`, over the attempts that did.
    pub eval_reset_steps: Option<f64>,
    /// Its mean reset-ensemble value `Q(s, π_r(s))` at the attempts' starts.
    pub eval_reset_q: Option<f64>,
    /// Its mean discounted reset return obtained from there (the critics' units).
    pub eval_reset_return: Option<f64>,
    /// Its mean standard deviation of the ensemble's values at the attempts' starts.
    pub eval_reset_q_spread: Option<f64>,
}

impl MetricsRow {
    /// This row with the windowed statistics of `w`.
    pub fn with_recent(self, w: recent::Window) -> Self {
        MetricsRow {
            recent_reset_success_rate: w.reset_success_rate,
            recent_reset_length: w.reset_length,
            recent_forward_episode_length: w.forward_episode_length,
            hard_resets_per_10k: w.hard_resets_per_10k,
            irreversible_per_10k: w.irreversible_per_10k,
            recent_forward_reward: w.forward_reward,
            ..self
        }
    }

    /// This row with the reset success rates by where the attempts began, from `n`.
    pub fn with_reset_origins(self, n: &lnt_controller::Counters) -> Self {
        let [near, far, irreversible, after_abort] = n.reset_success_by_origin();
        MetricsRow {
            reset_success_near: near,
            reset_success_far: far,
            reset_success_irreversible: irreversible,
            reset_success_after_abort: after_abort,
            ..self
        }
    }

    /// This row with the evaluation `e` (its reward, safe reward and irreversible steps), if
    /// one finished since the last row.
    pub fn with_evaluation(self, e: Option<&Evaluation>) -> Self {
        match e {
            None => self,
            Some(e) => MetricsRow {
                eval_reward: Some(e.reward_per_step),
                eval_safe_reward: Some(e.safe_reward_per_step),
                eval_irreversible_fraction: Some(e.irreversible_fraction()),
                ..self
            },
        }
    }

    /// This row with the reset evaluation `e`, if one finished since the last row.
    pub fn with_reset_evaluation(self, e: Option<&ResetEvaluation>) -> Self {
        match e {
            None => self,
            Some(e) => MetricsRow {
                eval_reset_success_rate: Some(e.success_rate()),
                eval_reset_steps: e.steps_to_reset,
                eval_reset_q: Some(e.q_start),
                eval_reset_return: Some(e.return_obtained),
                eval_reset_q_spread: Some(e.q_spread),
                ..self
            },
        }
    }

    /// The CSV header: the field names in order.
    pub fn header() -> Vec<String> {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.serialize(MetricsRow::default()).expect("a row serializes");
        let bytes = w.into_inner().expect("an in-memory writer");
        let text = String::from_utf8(bytes).expect("UTF-8 names");
        text.lines()
            .next()
            .unwrap_or("")
            .split(',')
            .map(str::to_string)
            .collect()
    }
}

impl MetricsRow {
    /// `(TensorBoard tag, value)` of every present field but the wall time.
    pub fn scalars(&self) -> Vec<(&'static str, f64)> {
        let mut v = vec![
            ("lnt/env_steps", self.env_steps as f64),
            ("lnt/forward_steps", self.forward_steps as f64),
            ("lnt/reset_steps", self.reset_steps as f64),
            ("train/learner_updates", self.learner_updates as f64),
            ("lnt/hard_resets", self.hard_resets as f64),
            ("lnt/early_aborts", self.early_aborts as f64),
            ("lnt/status_quo_hard_resets", self.status_quo_hard_resets as f64),
            ("lnt/irreversible_entries", self.irreversible_entries as f64),
            (
                "lnt/irreversible_entries_reset",
                self.irreversible_entries_reset as f64,
            ),
            ("lnt/reset_success_rate", self.reset_success_rate),
            ("lnt/forward_episode_length", self.forward_episode_length),
            ("time/env_steps_per_s", self.env_steps_per_s),
            ("time/updates_per_s", self.updates_per_s),
            ("train/policy_lag", self.policy_lag),
        ];
        if let Some(r) = self.eval_reward {
            v.push(("eval/reward", r));
        }
        if let Some(s) = self.reset_q_spread {
            v.push(("lnt/reset_q_spread", s));
        }
        for (tag, value) in [
            ("lnt/recent_reset_success_rate", self.recent_reset_success_rate),
            ("lnt/recent_reset_length", self.recent_reset_length),
            (
                "lnt/recent_forward_episode_length",
                self.recent_forward_episode_length,
            ),
            ("lnt/hard_resets_per_10k", self.hard_resets_per_10k),
            ("lnt/irreversible_per_10k", self.irreversible_per_10k),
            ("train/forward_reward", self.recent_forward_reward),
            ("eval/safe_reward", self.eval_safe_reward),
            ("eval/irreversible_fraction", self.eval_irreversible_fraction),
            ("lnt/reset_success_near", self.reset_success_near),
            ("lnt/reset_success_far", self.reset_success_far),
            ("lnt/reset_success_irreversible", self.reset_success_irreversible),
            ("lnt/reset_success_after_abort", self.reset_success_after_abort),
            ("eval/reset_success_rate", self.eval_reset_success_rate),
            ("eval/reset_steps", self.eval_reset_steps),
            ("eval/reset_q", self.eval_reset_q),
            ("eval/reset_return", self.eval_reset_return),
            ("eval/reset_q_spread", self.eval_reset_q_spread),
        ] {
            if let Some(x) = value {
                v.push((tag, x));
            }
        }
        v
    }
}

/// Writes every row to `metrics.csv` and to a TensorBoard event file in the run directory.
pub struct MetricsSink {
    csv: csv::Writer<File>,
    events: tensorboard::EventWriter,
}

impl MetricsSink {
    /// Opens both files in `dir`. A run resumed from a checkpoint at `resumed_at` env steps keeps
    /// the CSV rows up to that point (rows written after the checkpoint, by the process that
    /// crashed, would repeat env steps) and appends; a new run starts the CSV afresh.
    pub fn open(dir: &Path, resumed_at: Option<u64>) -> std::io::Result<Self> {
        let path = dir.join("metrics.csv");
        // A learner that died before its first row left the file empty: it starts again.
        let has_rows = std::fs::metadata(&path).is_ok_and(|m| m.len() > 0);
        let append = match resumed_at {
            Some(at) if has_rows => {
                keep_rows_up_to(&path, at)?;
                true
            }
            _ => false,
        };
        let file = std::fs::OpenOptions::new()
            .create(true)
            .write(true)
            .append(append)
            .truncate(!append)
            .open(&path)?;
        let csv = csv::WriterBuilder::new().has_headers(!append).from_writer(file);
        Ok(MetricsSink {
            csv,
            events: tensorboard::EventWriter::create(dir)?,
        })
    }

    /// Records one row, stepped by env steps in TensorBoard.
    pub fn write(&mut self, row: &MetricsRow) -> std::io::Result<()> {
        self.csv.serialize(row).map_err(std::io::Error::other)?;
        self.csv.flush()?;
        for (tag, value) in row.scalars() {
            self.events.scalar(tag, row.env_steps, value)?;
        }
        self.events.flush()
    }
}

/// Rewrites the CSV at `path` without its rows past `env_steps` (atomically: a new file renamed
/// over the old one), under the current [`MetricsRow::header`]: a column the file lacks (it was
/// written by an older lnt) is empty in its rows. A file whose header lacks `env_steps` is
/// refused by name. A last row cut short (the learner died while writing it) is dropped.
fn keep_rows_up_to(path: &Path, env_steps: u64) -> std::io::Result<()> {
    let bad = |what: String| std::io::Error::other(format!("'{}': {what}", path.display()));
    let mut reader = csv::ReaderBuilder::new()
        .flexible(true)
        .from_path(path)
        .map_err(|e| bad(e.to_string()))?;
    let header = reader.headers().map_err(|e| bad(e.to_string()))?.clone();
    let column = header
        .iter()
        .position(|h| h == "env_steps")
        .ok_or_else(|| bad("the header has no env_steps column".into()))?;
    let now = MetricsRow::header();
    let from: Vec<Option<usize>> = now.iter().map(|n| header.iter().position(|h| h == n)).collect();
    let tmp = path.with_extension("csv.tmp");
    let mut writer = csv::Writer::from_path(&tmp).map_err(|e| bad(e.to_string()))?;
    writer.write_record(&now).map_err(|e| bad(e.to_string()))?;
    let records = reader
        .records()
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| bad(e.to_string()))?;
    let cut = records.last().is_some_and(|r| r.len() < header.len());
    for (i, record) in records.iter().enumerate() {
        if record.len() != header.len() {
            if cut && i + 1 == records.len() {
                break;
            }
            return Err(bad(format!(
                "a row of {} fields under a header of {}: {record:?}",
                record.len(),
                header.len()
            )));
        }
        let at: u64 = record
            .get(column)
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| bad(format!("a row without a valid env_steps: {record:?}")))?;
        if at <= env_steps {
            let row = from.iter().map(|i| i.and_then(|i| record.get(i)).unwrap_or(""));
            writer.write_record(row).map_err(|e| bad(e.to_string()))?;
        }
    }
    writer.flush()?;
    drop(writer);
    std::fs::rename(&tmp, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_go_to_csv_and_tensorboard_with_the_same_keys() {
        let dir = std::env::temp_dir().join(format!("lnt-metrics-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let mut sink = MetricsSink::open(&dir, None).unwrap();
        let row = MetricsRow {
            env_steps: 100,
            hard_resets: 2,
            eval_reward: Some(0.5),
            ..Default::default()
        };
        sink.write(&row).unwrap();
        sink.write(&MetricsRow {
            env_steps: 200,
            ..row.clone()
        })
        .unwrap();
        drop(sink);
        sink = MetricsSink::open(&dir, Some(200)).unwrap();
        sink.write(&MetricsRow {
            env_steps: 250,
            ..row.clone()
        })
        .unwrap();
        drop(sink);
        // The checkpoint was at 200 env steps: the row at 250 came after it and goes.
        let mut again = MetricsSink::open(&dir, Some(200)).unwrap();
        again
            .write(&MetricsRow {
                env_steps: 300,
                eval_reward: None,
                ..row
            })
            .unwrap();
        let text = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines.len(),
            4,
            "one header, three rows, also after reopening: {text}"
        );
        assert!(lines[0].starts_with("wall_s,env_steps,"));
        assert!(lines[3].contains(",,"), "an absent eval reward is an empty field");
        let tb: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().starts_with("events.out.tfevents"))
            .collect();
        let steps: Vec<&str> = lines[1..].iter().filter_map(|l| l.split(',').nth(1)).collect();
        assert_eq!(
            steps,
            ["100", "200", "300"],
            "the row past the checkpoint is gone"
        );
        assert_eq!(tb.len(), 3, "one event file per sink, never replaced");
        // A file an older lnt wrote, without the newer columns, is carried over under the new
        // header with those columns empty.
        let old = "wall_s,env_steps,hard_resets\n1.5,100,2\n3.0,900,4\n";
        std::fs::write(dir.join("metrics.csv"), old).unwrap();
        let mut sink = MetricsSink::open(&dir, Some(500)).unwrap();
        sink.write(&MetricsRow {
            env_steps: 600,
            ..Default::default()
        })
        .unwrap();
        drop(sink);
        let mut reader = csv::Reader::from_path(dir.join("metrics.csv")).unwrap();
        assert_eq!(
            reader.headers().unwrap().iter().collect::<Vec<_>>(),
            MetricsRow::header()
        );
        let rows: Vec<csv::StringRecord> = reader.records().map(|r| r.unwrap()).collect();
        assert_eq!(rows.len(), 2);
        assert_eq!(
            (&rows[0][0], &rows[0][1], &rows[0][5], &rows[0][6]),
            ("1.5", "100", "2", "")
        );
        assert_eq!(&rows[1][1], "600");
        let records = tensorboard::read_records(&tb[0].path()).unwrap();
        assert!(records.len() > 10);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_learner_that_died_writing_its_metrics_resumes_them() {
        let dir = std::env::temp_dir().join(format!("lnt-metrics-died-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("metrics.csv");
        let rows = |text: &str| {
            std::fs::write(&path, text).unwrap();
            let mut sink = MetricsSink::open(&dir, Some(500))?;
            sink.write(&MetricsRow {
                env_steps: 600,
                ..Default::default()
            })?;
            drop(sink);
            let mut reader = csv::Reader::from_path(&path).unwrap();
            Ok::<_, std::io::Error>(
                reader
                    .records()
                    .map(|r| r.unwrap()[1].to_string())
                    .collect::<Vec<_>>(),
            )
        };
        // Before its first row: an empty file.
        assert_eq!(rows("").unwrap(), ["600"]);
        // In the middle of a row: the part written goes.
        assert_eq!(
            rows("wall_s,env_steps,hard_resets\n1.5,100,2\n3.0,4").unwrap(),
            ["100", "600"]
        );
        // A short row before the last is damage, not a crash: refused by name.
        let e = rows("wall_s,env_steps,hard_resets\n1.5,100\n3.0,400,4\n").unwrap_err();
        assert!(e.to_string().contains("a row of 2 fields"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn an_evaluation_fills_its_reward_safe_reward_and_time_in_irreversible_states() {
        let e = Evaluation {
            reward_per_step: 0.09,
            steps: 1000,
            episodes: 2,
            irreversible_steps: 750,
            safe_reward_per_step: 0.06,
            resets: None,
        };
        let row = MetricsRow::default().with_evaluation(Some(&e));
        assert_eq!(
            (
                row.eval_reward,
                row.eval_safe_reward,
                row.eval_irreversible_fraction
            ),
            (Some(0.09), Some(0.06), Some(0.75))
        );
        let tags: Vec<&str> = row.scalars().iter().map(|(t, _)| *t).collect();
        assert!(tags.contains(&"eval/safe_reward") && tags.contains(&"eval/irreversible_fraction"));
        assert_eq!(MetricsRow::default().with_evaluation(None), MetricsRow::default());
    }
}
