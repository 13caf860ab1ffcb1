//! The runner's progress display: the runs done, each running run with its env steps, and the
//! time left. On a terminal, bars redrawn in place; elsewhere, a line per event and a status line
//! a minute.

use super::catalog::Kind;
use super::plan::{Run, Status, expected_rate, speed_variant};
use super::store::RunResult;
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::collections::HashMap;
use std::io::IsTerminal;
use std::path::Path;
use std::time::{Duration, Instant};

/// A gridworld study's expected seconds (it is short).
const GRIDWORLD_S: f64 = 60.0;

/// Formats seconds as `1h02m`, `4m05s` or `12s`.
pub fn duration(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    if s >= 3600 {
        format!("{}h{:02}m", s / 3600, (s % 3600) / 60)
    } else if s >= 60 {
        format!("{}m{:02}s", s / 60, s % 60)
    } else {
        format!("{s}s")
    }
}

/// Seconds `run` still needs from `at` env steps, at the rate the stored runs say.
pub fn seconds_left(run: &Run, at: u64, rates: &[(String, String, f64)]) -> f64 {
    match run.kind {
        Kind::Gridworld => GRIDWORLD_S,
        Kind::Train => run.steps.saturating_sub(at) as f64 / expected_rate(&run.task, &run.flags, rates),
    }
}

/// The runner's display.
pub struct Progress {
    total: usize,
    done: usize,
    jobs: usize,
    rates: Vec<(String, String, f64)>,
    bars: Option<(MultiProgress, ProgressBar)>,
    running: HashMap<String, ProgressBar>,
    /// When each running run was first seen with env steps, and at how many.
    seen: HashMap<String, (Instant, u64)>,
    last_line: Instant,
}

impl Progress {
    /// A display of `total` runs of which `done` are done, `jobs` at a time, estimating with the
    /// stored runs' `rates` (task, [`super::plan::speed_variant`], env steps/s).
    pub fn new(total: usize, done: usize, jobs: usize, rates: Vec<(String, String, f64)>) -> Self {
        let bars = std::io::stderr().is_terminal().then(|| {
            let multi = MultiProgress::with_draw_target(ProgressDrawTarget::stderr_with_hz(2));
            let top = multi.add(ProgressBar::new(total as u64));
            top.set_style(
                ProgressStyle::with_template("runs {pos}/{len} done · {msg}").expect("a valid template"),
            );
            top.set_position(done as u64);
            (multi, top)
        });
        Progress {
            total,
            done,
            jobs: jobs.max(1),
            rates,
            bars,
            running: HashMap::new(),
            seen: HashMap::new(),
            last_line: Instant::now(),
        }
    }

    fn line(&self, text: &str) {
        match &self.bars {
            Some((multi, _)) => {
                let _ = multi.println(text);
            }
            None => lnt_shared::tell!("{text}"),
        }
    }

    /// A run began (`st`: from where).
    pub fn started(&mut self, run: &Run, st: Status) {
        let from = match st {
            Status::Partial { env_steps } => format!(" (going on from about {env_steps} env steps)"),
            Status::Started => " (again: it had no checkpoint)".into(),
            _ => String::new(),
        };
        self.line(&format!(
            "[{}/{}] start {}{from}",
            self.done, self.total, run.label
        ));
        if let Some((multi, _)) = &self.bars {
            let bar = multi.add(ProgressBar::new(run.steps.max(1)));
            bar.set_style(
                ProgressStyle::with_template("  {msg} {bar:30} {pos}/{len} env steps · {eta} left")
                    .expect("a valid template"),
            );
            bar.set_message(run.label.clone());
            self.running.insert(run.key.clone(), bar);
        }
    }

    fn drop_bar(&mut self, key: &str) {
        if let (Some(bar), Some((multi, _))) = (self.running.remove(key), &self.bars) {
            bar.finish_and_clear();
            multi.remove(&bar);
        }
    }

    /// A run finished and was stored.
    pub fn finished(&mut self, run: &Run, r: &RunResult) {
        self.done += 1;
        self.drop_bar(&run.key);
        self.seen.remove(&run.key);
        if let Some((s, _)) = r.train() {
            self.rates
                .push((run.task.clone(), speed_variant(&run.flags), s.env_steps_per_s));
        }
        let what = match r.train() {
            Some((s, _)) => format!(
                ": final eval {}, {} hard resets (status quo would need {}), {}",
                s.final_eval_reward.map_or("-".into(), |v| format!("{v:.3}")),
                s.hard_resets,
                s.status_quo_hard_resets,
                duration(s.wall_s)
            ),
            None => String::new(),
        };
        self.line(&format!(
            "[{}/{}] done  {}{what}",
            self.done, self.total, run.label
        ));
        if let Some((_, top)) = &self.bars {
            top.set_position(self.done as u64);
        }
    }

    /// A run was stopped by a signal after `after`; its checkpoint is saved.
    pub fn stopped(&mut self, run: &Run, after: Duration) {
        self.drop_bar(&run.key);
        self.line(&format!(
            "stopped {} after {}; it goes on from its checkpoint next time",
            run.label,
            duration(after.as_secs_f64())
        ));
    }

    /// A run failed.
    pub fn failed(&mut self, run: &Run, why: &str, log: &Path) {
        self.drop_bar(&run.key);
        self.line(&format!(
            "FAILED {} ({why}); its output: {}",
            run.label,
            log.display()
        ));
    }

    /// The running runs (with their env steps so far) and the runs waiting.
    pub fn tick<'a>(&mut self, running: &[(&Run, Option<u64>)], pending: impl Iterator<Item = &'a Run>) {
        let mut left: f64 = pending.map(|r| seconds_left(r, 0, &self.rates)).sum();
        for (run, at) in running {
            let at = at.unwrap_or(0);
            let (since, from) = *self.seen.entry(run.key.clone()).or_insert((Instant::now(), at));
            let t = since.elapsed().as_secs_f64();
            // A run's own rate once it has run a while, else what the stored runs say.
            left += if run.kind == Kind::Train && t > 30.0 && at > from {
                run.steps.saturating_sub(at) as f64 * t / (at - from) as f64
            } else {
                seconds_left(run, at, &self.rates)
            };
            if let Some(bar) = self.running.get(&run.key) {
                bar.set_position(at);
            }
        }
        let left = left / self.jobs as f64;
        match &self.bars {
            Some((_, top)) => top.set_message(format!(
                "{} running · about {} left",
                running.len(),
                duration(left)
            )),
            None if self.last_line.elapsed() >= Duration::from_secs(60) => {
                self.last_line = Instant::now();
                let now: Vec<String> = running
                    .iter()
                    .map(|(r, at)| format!("{} at {}/{}", r.label, at.unwrap_or(0), r.steps))
                    .collect();
                lnt_shared::tell!(
                    "[{}/{}] running: {} · about {} left",
                    self.done,
                    self.total,
                    now.join("; "),
                    duration(left)
                );
            }
            None => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_read_as_a_person_would_write_them() {
        assert_eq!(duration(12.4), "12s");
        assert_eq!(duration(245.0), "4m05s");
        assert_eq!(duration(3720.0), "1h02m");
        assert_eq!(duration(-3.0), "0s");
    }
}
