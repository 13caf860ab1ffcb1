//! The progress display of a training run: a bar on a terminal, a plain line every 15 s when
//! standard error is not one (a log file, CI).

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// Seconds between two plain progress lines.
const PLAIN_LINE_EVERY: Duration = Duration::from_secs(15);

/// Shows how far a run has come.
pub struct ProgressDisplay {
    bar: Option<ProgressBar>,
    budget: u64,
    last_line: Instant,
}

impl ProgressDisplay {
    /// A display for a run of `budget` env steps.
    pub fn new(budget: u64) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = ProgressBar::new(budget);
            let style = ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} env steps {msg}",
            )
            .expect("a valid template");
            bar.set_style(style);
            bar
        });
        ProgressDisplay {
            bar,
            budget,
            last_line: Instant::now(),
        }
    }

    /// Shows `msg` after `env_steps` of the budget (`decisions` on the bar, which also counts
    /// early aborts), `wall_s` into the run.
    pub fn show(&mut self, env_steps: u64, decisions: u64, wall_s: f64, msg: &str) {
        match &self.bar {
            Some(bar) => {
                bar.set_position(decisions);
                bar.set_message(msg.to_string());
            }
            None if self.last_line.elapsed() >= PLAIN_LINE_EVERY => {
                self.last_line = Instant::now();
                lnt_shared::tell!("[{wall_s:>6.0} s] {env_steps}/{} env steps {msg}", self.budget);
            }
            None => {}
        }
    }

    /// Clears the bar.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
