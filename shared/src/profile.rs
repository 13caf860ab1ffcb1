//! Where a process's time goes: named scopes timed on every thread, summed per name, and the
//! busy and idle time of each core over the same span (`deploy/lnt train --profile`).
//!
//! Off by default: a [`scope`] then costs one relaxed atomic load. When [`enable`]d, a scope
//! reads the clock when it opens and closes and adds the interval to its thread's table under
//! the scope's `(group, name)`; [`Report::take`] sums every thread's table. A scope's time is the
//! time of the thread that ran it, so the times of scopes run in parallel add up to more than
//! the wall time, and a scope inside another is also counted in the outer one.

use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

static ENABLED: AtomicBool = AtomicBool::new(false);

type Table = BTreeMap<(&'static str, &'static str), (Duration, u64)>;

/// Every thread's table, for [`Report::take`].
static THREADS: Mutex<Vec<Arc<Mutex<Table>>>> = Mutex::new(Vec::new());

thread_local! {
    static LOCAL: Arc<Mutex<Table>> = {
        let table = Arc::new(Mutex::new(Table::new()));
        THREADS.lock().unwrap_or_else(|e| e.into_inner()).push(table.clone());
        table
    };
}

/// Turns the scopes on in this process (from now on) and starts the span of the report.
pub fn enable() -> Span {
    ENABLED.store(true, Ordering::Relaxed);
    Span {
        wall: Instant::now(),
        cores: core_times(),
    }
}

/// Whether scopes are timed.
pub fn enabled() -> bool {
    ENABLED.load(Ordering::Relaxed)
}

/// A timed scope: its time is added under `(group, name)` when it is dropped.
#[must_use = "a scope times until it is dropped"]
pub struct Scope {
    key: (&'static str, &'static str),
    start: Option<Instant>,
}

/// Opens a scope (a no-op unless [`enable`]d).
pub fn scope(group: &'static str, name: &'static str) -> Scope {
    Scope {
        key: (group, name),
        start: enabled().then(Instant::now),
    }
}

impl Drop for Scope {
    fn drop(&mut self) {
        if let Some(start) = self.start {
            let spent = start.elapsed();
            LOCAL.with(|t| {
                let mut t = t.lock().unwrap_or_else(|e| e.into_inner());
                let e = t.entry(self.key).or_default();
                e.0 += spent;
                e.1 += 1;
            });
        }
    }
}

/// Times `f` as a scope.
pub fn timed<T>(group: &'static str, name: &'static str, f: impl FnOnce() -> T) -> T {
    let _s = scope(group, name);
    f()
}

/// Busy and idle jiffies of each core (`/proc/stat`), empty where there is none.
fn core_times() -> Vec<(u64, u64)> {
    let Ok(stat) = std::fs::read_to_string("/proc/stat") else {
        return Vec::new();
    };
    stat.lines()
        .filter(|l| l.starts_with("cpu") && l.as_bytes().get(3).is_some_and(u8::is_ascii_digit))
        .map(|l| {
            let v: Vec<u64> = l
                .split_whitespace()
                .skip(1)
                .filter_map(|x| x.parse().ok())
                .collect();
            // user nice system idle iowait irq softirq steal
            let idle = v.get(3).copied().unwrap_or(0) + v.get(4).copied().unwrap_or(0);
            let busy = v.iter().take(8).sum::<u64>().saturating_sub(idle);
            (busy, idle)
        })
        .collect()
}

/// This process's CPU time so far (user + system, `/proc/self/stat`), if known.
fn process_cpu() -> Option<Duration> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name's closing parenthesis: utime and stime are the 12th and 13th.
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: u64 = f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?;
    Some(Duration::from_secs_f64(ticks as f64 / 100.0))
}

/// The start of a profiled span.
pub struct Span {
    wall: Instant,
    cores: Vec<(u64, u64)>,
}

/// One scope's total.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Entry {
    /// What the scope belongs to (`learner`, `forward agent`, `actor`, ...).
    pub group: &'static str,
    /// What it times.
    pub name: &'static str,
    /// Seconds, summed over threads.
    pub seconds: f64,
    /// Times it ran.
    pub count: u64,
}

/// What a profiled span measured.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    /// Wall seconds of the span.
    pub wall_s: f64,
    /// This process's CPU seconds (user + system) since it started.
    pub process_cpu_s: Option<f64>,
    /// Per core: the fraction of the span it was busy (any process), from `/proc/stat`.
    pub core_busy: Vec<f64>,
    /// The scopes, by group and name.
    pub entries: Vec<Entry>,
}

impl Report {
    /// The report of the span since `span` began: every thread's scopes so far.
    pub fn take(span: &Span) -> Report {
        let mut sum = Table::new();
        for t in THREADS.lock().unwrap_or_else(|e| e.into_inner()).iter() {
            for (k, (d, n)) in t.lock().unwrap_or_else(|e| e.into_inner()).iter() {
                let e = sum.entry(*k).or_default();
                e.0 += *d;
                e.1 += n;
            }
        }
        let now = core_times();
        let core_busy = span
            .cores
            .iter()
            .zip(&now)
            .map(|((b0, i0), (b1, i1))| {
                let (busy, idle) = (b1.saturating_sub(*b0), i1.saturating_sub(*i0));
                if busy + idle == 0 {
                    0.0
                } else {
                    busy as f64 / (busy + idle) as f64
                }
            })
            .collect();
        Report {
            wall_s: span.wall.elapsed().as_secs_f64(),
            process_cpu_s: process_cpu().map(|d| d.as_secs_f64()),
            core_busy,
            entries: sum
                .into_iter()
                .map(|((group, name), (d, count))| Entry {
                    group,
                    name,
                    seconds: d.as_secs_f64(),
                    count,
                })
                .collect(),
        }
    }

    /// A table for people: per scope, seconds, share of the wall time, calls and µs a call.
    pub fn table(&self, title: &str) -> String {
        let mut out = format!("{title}: {:.1} s of wall time", self.wall_s);
        if let Some(cpu) = self.process_cpu_s {
            out += &format!(", {cpu:.1} s of this process's CPU");
        }
        if !self.core_busy.is_empty() {
            let busy: Vec<String> = self
                .core_busy
                .iter()
                .map(|b| format!("{:.0}%", b * 100.0))
                .collect();
            out += &format!("; cores busy (any process): {}", busy.join(", "));
        }
        let g = self
            .entries
            .iter()
            .map(|e| e.group.chars().count())
            .max()
            .unwrap_or(0)
            .max(5);
        let n = self
            .entries
            .iter()
            .map(|e| e.name.chars().count())
            .max()
            .unwrap_or(0)
            .max(5);
        out += &format!(
            "\n  {:<g$} {:<n$} {:>8} {:>7} {:>9} {:>9}\n",
            "group", "scope", "seconds", "% wall", "calls", "µs/call"
        );
        for e in &self.entries {
            out += &format!(
                "  {:<g$} {:<n$} {:>8.2} {:>7.1} {:>9} {:>9.1}\n",
                e.group,
                e.name,
                e.seconds,
                100.0 * e.seconds / self.wall_s.max(1e-9),
                e.count,
                1e6 * e.seconds / e.count.max(1) as f64
            );
        }
        out
    }
}

/// Writes `report` to `RUN_DIR/profile/<process>.json` and prints its table to stderr.
pub fn save(report: &Report, run_dir: &std::path::Path, process: &str) -> Result<(), String> {
    crate::tell!("{}", report.table(&format!("profile of {process}")).trim_end());
    let dir = run_dir.join("profile");
    let path = dir.join(format!("{process}.json"));
    let json = serde_json::to_string_pretty(report).map_err(|e| e.to_string())?;
    std::fs::create_dir_all(&dir)
        .and_then(|()| std::fs::write(&path, json + "\n"))
        .map_err(|e| format!("cannot write the profile '{}': {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scopes_add_up_per_name_across_threads() {
        // Disabled scopes record nothing; the test runs its own names, as tests share the process.
        {
            let _s = scope("test-off", "nothing");
        }
        let span = enable();
        std::thread::scope(|s| {
            for _ in 0..2 {
                s.spawn(|| {
                    for _ in 0..3 {
                        let _s = scope("test", "sleep");
                        std::thread::sleep(Duration::from_millis(2));
                    }
                });
            }
        });
        let r = Report::take(&span);
        let e = r
            .entries
            .iter()
            .find(|e| (e.group, e.name) == ("test", "sleep"))
            .unwrap();
        assert_eq!(e.count, 6);
        assert!(
            e.seconds >= 0.012 && e.seconds < r.wall_s * 2.0 + 0.01,
            "{e:?} in {}",
            r.wall_s
        );
        assert!(r.entries.iter().all(|e| e.group != "test-off"));
        assert!(r.table("t").contains("sleep"));
        assert!(r.core_busy.iter().all(|b| (0.0..=1.0).contains(b)));
    }
}
