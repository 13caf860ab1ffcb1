//! `deploy/lnt experiment`: a tiny experiment interrupted and run again goes on without redoing
//! its finished run; its figure and tables are drawn and redrawn; bad input is refused by name.

use lnt_tests::{bin, deploy, root, scratch, stderr, stdout};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn experiment(args: &[&str]) -> Command {
    bin("lnt-learner");
    let mut cmd = Command::new(root().join("deploy/lnt"));
    cmd.arg("experiment")
        .args(args)
        .env("LNT_SKIP_BUILD", "1")
        .current_dir(root());
    cmd
}

fn stored(results: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(results.join("runs"))
        .map(|d| {
            d.flatten()
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "json"))
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

fn wait_exit(child: &mut Child, limit: Duration) -> i32 {
    let start = Instant::now();
    loop {
        if let Some(s) = child.try_wait().expect("wait") {
            return s.code().expect("an exit code");
        }
        assert!(start.elapsed() < limit, "the runner did not end within {limit:?}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Whether a run other than `first_key` has written a metrics row in `out`.
fn second_run_trains(out: &Path, first_key: &std::ffi::OsStr) -> bool {
    let Ok(dirs) = std::fs::read_dir(out.join("runs")) else {
        return false;
    };
    dirs.flatten()
        .filter(|d| d.file_name() != first_key)
        .any(|d| std::fs::read_to_string(d.path().join("metrics.csv")).is_ok_and(|t| t.lines().count() >= 2))
}

fn is_png(path: &Path) -> bool {
    std::fs::read(path).is_ok_and(|b| b.len() > 1000 && b.starts_with(b"\x89PNG\r\n\x1a\n"))
}

#[test]
fn an_interrupted_experiment_goes_on_without_redoing_its_finished_run() {
    let dir = scratch("experiment-resume");
    let (out, results) = (dir.join("out"), dir.join("results"));
    let (out_s, results_s) = (out.display().to_string(), results.display().to_string());
    let args = [
        "smoke",
        "--steps",
        "4000",
        "--jobs",
        "1",
        "--out",
        &out_s,
        "--results",
        &results_s,
    ];
    let mut child = experiment(&args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the runner starts");
    // Stop it once the first run is stored, while the second trains.
    let start = Instant::now();
    while stored(&results).is_empty() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the runner ended before its first run was stored"
        );
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "no run was stored within 300 s"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let first = stored(&results);
    let first_bytes = std::fs::read(&first[0]).unwrap();
    let first_mtime = std::fs::metadata(&first[0]).unwrap().modified().unwrap();
    // The signal goes in once the second run trains (its first metrics row is written), so that
    // it has a checkpoint to save; before, it could land while the run starts up.
    let first_key = first[0].file_stem().unwrap().to_owned();
    while !second_run_trains(&out, &first_key) {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the runner ended before its second run trained"
        );
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "the second run did not train within 300 s"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let code = wait_exit(&mut child, Duration::from_secs(120));
    let log = {
        use std::io::Read;
        let mut s = String::new();
        child.stderr.take().unwrap().read_to_string(&mut s).unwrap();
        s
    };
    assert_eq!(code, 130, "a stopped experiment exits 130: {log}");
    assert_eq!(
        stored(&results).len(),
        1,
        "the interrupted run is not stored: {log}"
    );
    assert!(log.contains("stopped"), "{log}");
    let partial: Vec<PathBuf> = std::fs::read_dir(out.join("runs"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.join("checkpoint").is_dir())
        .collect();
    assert_eq!(partial.len(), 2, "both runs have a checkpoint");

    let dry = experiment(&[&args[..], &["--dry-run"]].concat())
        .output()
        .unwrap();
    let listing = stdout(&dry);
    assert!(
        listing.contains("done") && listing.contains("partial ("),
        "{listing}"
    );
    assert!(listing.contains("1 of 2 runs done"), "{listing}");

    let again = experiment(&args).output().unwrap();
    let text = stderr(&again);
    assert_eq!(again.status.code(), Some(0), "{text}{}", stdout(&again));
    assert!(text.contains("going on from"), "the second run resumes: {text}");
    assert!(
        !text.contains("start smoke pusher LNT"),
        "the finished run is not run again: {text}"
    );
    let both = stored(&results);
    assert_eq!(both.len(), 2);
    assert_eq!(
        std::fs::read(&first[0]).unwrap(),
        first_bytes,
        "the finished run's results are kept as they were"
    );
    assert_eq!(
        std::fs::metadata(&first[0]).unwrap().modified().unwrap(),
        first_mtime
    );
    for p in &both {
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap();
        assert_eq!(v["summary"]["total_env_steps"], 4000, "{}", p.display());
        assert!(v["curve"]["env_steps"].as_array().is_some_and(|a| !a.is_empty()));
    }

    // The figure and the tables, drawn, then redrawn from the store alone.
    let figure = results.join("smoke.png");
    assert!(is_png(&figure), "the figure is a PNG");
    let tables = std::fs::read_to_string(results.join("tables.md")).unwrap();
    assert!(
        tables.contains("| pusher | LNT | 1 | 4000 |")
            && tables.contains("| pusher | status quo | 1 | 4000 |"),
        "{tables}"
    );
    std::fs::remove_file(&figure).unwrap();
    std::fs::remove_dir_all(&out).unwrap();
    let replot = experiment(&[&args[..], &["--plot-only"]].concat())
        .output()
        .unwrap();
    assert_eq!(replot.status.code(), Some(0), "{}", stderr(&replot));
    assert!(is_png(&figure), "--plot-only redraws the figure");
    let dry = experiment(&[&args[..], &["--dry-run"]].concat())
        .output()
        .unwrap();
    assert!(stdout(&dry).contains("2 of 2 runs done"), "{}", stdout(&dry));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_input_is_refused_by_name() {
    let dir = scratch("experiment-bad");
    let file = dir.join("a-file");
    std::fs::write(&file, "x").unwrap();
    let file_s = file.display().to_string();
    let results_s = dir.join("results").display().to_string();
    for (args, needle) in [
        (vec!["fig99"], "unknown experiment 'fig99'"),
        (vec!["fig6", "--seeds", "0"], "--seeds"),
        (vec!["fig6", "--steps", "0"], "--steps"),
        (vec!["fig6", "--jobs", "0"], "--jobs"),
        (vec!["fig6", "--out", &file_s], "--out"),
        (vec!["fig6", "--results", &file_s], "--results"),
    ] {
        let mut all = args.clone();
        if !args.contains(&"--results") {
            all.extend(["--results", &results_s]);
        }
        let o = deploy(&[&["experiment"][..], &all].concat());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
    }
    assert!(!dir.join("results").exists(), "nothing is written on bad input");
    let list = deploy(&["experiment", "--list"]);
    assert_eq!(list.status.code(), Some(0));
    for name in [
        "fig3",
        "fig5",
        "fig6",
        "fig7",
        "fig8",
        "fig9",
        "fig11",
        "fig13",
        "study-shaping",
        "study-cheetah-reset",
    ] {
        assert!(stdout(&list).contains(name), "{name}");
    }
    assert!(
        stdout(&list).contains("question: "),
        "a study asks a question, not the paper's claim"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
