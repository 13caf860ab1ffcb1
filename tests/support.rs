//! What the end-to-end tests share: the real release binaries (built once per test process),
//! running them, scratch directories, and what the training tests look at.

use serde_json::Value;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// The workspace root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ lives in the workspace")
        .to_path_buf()
}

fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR").map_or_else(|| root().join("target"), PathBuf::from)
}

/// The path of a release binary of the workspace, building all of them once per test process
/// (cargo does nothing when they are fresh).
pub fn bin(name: &str) -> PathBuf {
    static BUILT: OnceLock<()> = OnceLock::new();
    BUILT.get_or_init(|| {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let status = Command::new(cargo)
            .args(["build", "--release", "--quiet", "--bins"])
            .current_dir(root())
            .status()
            .expect("cargo runs");
        assert!(status.success(), "building the release binaries failed");
    });
    target_dir().join("release").join(name)
}

/// Runs `program` with `args` and returns its output.
pub fn run(program: &Path, args: &[&str]) -> Output {
    Command::new(program)
        .args(args)
        .current_dir(root())
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", program.display()))
}

/// Runs `deploy/lnt` (with the binaries [`bin`] built) and returns its output.
pub fn deploy(args: &[&str]) -> Output {
    bin("lnt-learner");
    Command::new(root().join("deploy/lnt"))
        .args(args)
        .env("LNT_SKIP_BUILD", "1")
        .current_dir(root())
        .output()
        .expect("deploy/lnt runs")
}

/// The standard error of a finished command, as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The standard output of a finished command, as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A fresh, empty scratch directory for one test, removed when it goes out of scope (a run leaves
/// tens of megabytes of checkpoint), except while a test is failing: then it is kept to look into,
/// and its path printed.
pub struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("kept the failing test's directory {}", self.0.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// A fresh, empty [`Scratch`] directory named `name` (and the test process).
pub fn scratch(name: &str) -> Scratch {
    let dir = std::env::temp_dir().join(format!("lnt-tests-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch directory");
    Scratch(dir)
}

/// Settings that make a short run learn at once and evaluate often.
pub const SHORT: &[&str] = &[
    "--set",
    "forward.warmup_steps=200",
    "--set",
    "reset.warmup_steps=200",
    "--set",
    "learner.eval_every=500",
    "--set",
    "learner.eval_steps=200",
];

/// An in-process `lnt-learner train` of `head`, the [`SHORT`] settings and `extra` in a scratch
/// directory named `tag`; its summary without the timings (which differ between two runs).
pub fn inline_summary(tag: &str, head: &[&str], extra: &[&str]) -> Value {
    inline_run(tag, head, extra).0
}

/// [`inline_summary`] and the run's directory, for a test that looks further into it.
pub fn inline_run(tag: &str, head: &[&str], extra: &[&str]) -> (Value, Scratch) {
    let dir = scratch(tag);
    let mut args = vec!["train", "--inline"];
    args.extend_from_slice(head);
    args.extend_from_slice(SHORT);
    args.extend_from_slice(extra);
    args.extend_from_slice(&["--run-dir", dir.to_str().unwrap()]);
    let out = run(&bin("lnt-learner"), &args);
    assert!(out.status.success(), "{}", stderr(&out));
    (timeless_summary(&dir), dir)
}

/// The run's `summary.json` without the timings (which differ between two runs).
pub fn timeless_summary(dir: &Path) -> Value {
    let mut s = summary(dir);
    for timing in ["wall_s", "env_steps_per_s", "updates_per_s", "actor_ipc_fraction"] {
        s.as_object_mut().unwrap().remove(timing);
    }
    s
}

/// The run's `summary.json`.
pub fn summary(dir: &Path) -> Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("valid JSON")
}

/// The files in `/dev/shm` now.
pub fn shm_files() -> BTreeSet<String> {
    std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default()
}

/// The lnt processes whose command line names `dir`, as `pgrep -af` lists them.
pub fn processes_of(dir: &Path) -> Vec<String> {
    let out = Command::new("pgrep")
        .args(["-af", &dir.to_string_lossy()])
        .output()
        .expect("pgrep runs");
    // The directory as a whole path: scratch directories share prefixes ("restart",
    // "restarts-budget"), and the tests of one binary run at once.
    let dir = dir.to_string_lossy();
    let names_dir = |l: &str| {
        l.match_indices(dir.as_ref())
            .any(|(i, _)| matches!(l[i + dir.len()..].chars().next(), None | Some('/' | ' ')))
    };
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter(|l| (l.contains("lnt-actor") || l.contains("lnt-learner")) && names_dir(l))
        .map(String::from)
        .collect()
}

/// `deploy/lnt ARGS` started in the background with the built binaries, its output piped; with
/// `own_group`, in a process group of its own (the group a terminal's Ctrl-C reaches).
pub fn spawn_deploy(args: &[&str], own_group: bool) -> std::process::Child {
    spawn_deploy_with(args, own_group, &[])
}

/// Gives the termination signals their default action, as under a terminal (a test run under
/// `nohup` or as a background job starts with some ignored, which its children would inherit,
/// and a script cannot trap a signal ignored at its start). For `pre_exec`.
pub fn default_signals() {
    for sig in [libc::SIGHUP, libc::SIGINT, libc::SIGQUIT, libc::SIGTERM] {
        // SAFETY: signal is async-signal-safe.
        unsafe { libc::signal(sig, libc::SIG_DFL) };
    }
}

/// [`spawn_deploy`] with the environment variables `env` set.
pub fn spawn_deploy_with(args: &[&str], own_group: bool, env: &[(&str, &str)]) -> std::process::Child {
    use std::os::unix::process::CommandExt;
    let mut c = Command::new(root().join("deploy/lnt"));
    // SAFETY: default_signals only calls signal(2), which is async-signal-safe.
    unsafe {
        c.pre_exec(|| {
            default_signals();
            Ok(())
        });
    }
    c.args(args)
        .envs(env.iter().copied())
        .env("LNT_SKIP_BUILD", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    if own_group {
        c.process_group(0);
    }
    c.spawn().expect("deploy/lnt starts")
}

/// `train --run-dir DIR --overwrite`, the [`SHORT`] settings, then `extra`.
pub fn train_args<'a>(dir: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec!["train", "--run-dir", dir, "--overwrite"];
    a.extend_from_slice(SHORT);
    a.extend_from_slice(extra);
    a
}

/// Asserts that a command was refused as bad input (exit 2, no panic), naming each of `needles`.
pub fn refused(out: &std::process::Output, needles: &[&str]) {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(2), "exit code 2 expected: {err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "stderr should name {n:?}: {err}");
    }
}

/// Starts a learner process with no actors and waits until it is ready; returns it.
pub fn ready_learner(run_dir: &Path, launch: &Path, extra: &[&str]) -> std::process::Child {
    let child = Command::new(bin("lnt-learner"))
        .args([
            "train",
            "--steps",
            "100000",
            "--run-dir",
            run_dir.to_str().unwrap(),
            "--launch-file",
        ])
        .arg(launch)
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while !std::fs::read_to_string(launch).is_ok_and(|t| t.contains("ready=1")) {
        assert!(
            started.elapsed() < Duration::from_secs(30),
            "the learner never got ready"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    child
}

/// Sends `signal` (as `kill` spells it: `-INT`, `-9`) to `target`, a pid or `-PGID`; asserts
/// that it was delivered.
pub fn send_signal(signal: &str, target: &str) {
    let sent = Command::new("kill").args([signal, "--", target]).status();
    assert!(sent.is_ok_and(|s| s.success()), "kill {signal} {target} failed");
}

/// Asserts that a finished run of `deploy/lnt train` (`out`, its summary `s`) ran `steps` env
/// steps in `actors` actor processes, none restarted, trained, and evaluated at least 3 times.
pub fn assert_trained(s: &Value, out: &Output, steps: u64, actors: u64) {
    assert!(out.status.success(), "train failed: {}", stderr(out));
    assert_eq!(s["total_env_steps"], steps, "{s}");
    assert_eq!(
        s["actor_processes"],
        actors,
        "every actor sent transitions, and none was restarted: {}",
        stderr(out)
    );
    assert!(
        s["learner_updates"].as_u64().unwrap() > 100,
        "the learner trained: {s}"
    );
    let evals = s["eval_history"].as_array().unwrap();
    assert!(evals.len() >= 3, "the evaluator reported: {s}");
    assert!(
        evals
            .iter()
            .all(|e| (0.0..=1.0).contains(&e[1].as_f64().unwrap()))
    );
}

/// Asserts that no process of the run in `dir` and no shared-memory file made since `before`
/// is left.
pub fn assert_nothing_left(dir: &Path, before: &BTreeSet<String>) {
    assert!(
        processes_of(dir).is_empty(),
        "no process is left: {:?}",
        processes_of(dir)
    );
    let left: Vec<String> = shm_files()
        .difference(before)
        .filter(|f| !f.ends_with(".global_mgmt"))
        .cloned()
        .collect();
    assert!(left.is_empty(), "shared memory left behind: {left:?}");
}
