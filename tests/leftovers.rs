//! What runs leave behind. A run whose terminal goes away (the window or the SSH connection
//! closed: SIGHUP, and every later write to the terminal failing) and a run sent SIGQUIT stop as
//! Ctrl-C stops them: the checkpoint and the summary saved, exit code 130, no process and no
//! shared-memory file left. What a killed learner leaves, `deploy/lnt cleanup` removes. A test
//! binary of its own, so that no other test's shared memory comes and goes meanwhile.

use lnt_tests::{
    assert_nothing_left, bin, default_signals, deploy, processes_of, ready_learner, root, scratch,
    send_signal, shm_files, stdout, summary, train_args,
};
use std::os::fd::{FromRawFd, OwnedFd};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

fn wait_for_actors(dir: &Path, n: usize) {
    let started = Instant::now();
    while processes_of(dir)
        .iter()
        .filter(|l| l.contains("lnt-actor"))
        .count()
        < n
    {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "the actors never started"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    std::thread::sleep(Duration::from_secs(2));
}

fn assert_stopped_and_saved(dir: &Path, what: &str) {
    let s = summary(dir);
    assert_eq!(s["interrupted"], true, "{what}: {s}");
    let steps = s["total_env_steps"].as_u64().unwrap();
    assert!(steps > 0 && steps < 100_000, "{what}: {s}");
    assert!(
        dir.join("checkpoint/manifest.toml").exists(),
        "{what}: the checkpoint is saved"
    );
}

/// The tests of this binary one at a time: each compares the shared-memory files with what
/// was there before it.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

#[test]
fn a_closed_terminal_and_sigquit_stop_the_run_and_keep_its_checkpoint() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    bin("lnt-learner");
    let before = shm_files();

    // The terminal: a pseudo-terminal whose master side this test holds and then closes.
    let dir = scratch("hangup");
    let d = dir.to_str().unwrap();
    let (mut master, mut slave) = (0, 0);
    // SAFETY: openpty writes two new descriptors into the given integers.
    let r = unsafe {
        libc::openpty(
            &mut master,
            &mut slave,
            std::ptr::null_mut(),
            std::ptr::null(),
            std::ptr::null(),
        )
    };
    assert_eq!(r, 0, "openpty: {}", std::io::Error::last_os_error());
    // Neither side may leak into the children: a child holding the master would keep the
    // terminal from ever hanging up.
    for fd in [master, slave] {
        // SAFETY: fcntl on descriptors this process owns.
        assert_eq!(unsafe { libc::fcntl(fd, libc::F_SETFD, libc::FD_CLOEXEC) }, 0);
    }
    // SAFETY: `slave` is an open descriptor that nothing else owns; each dup is a new one.
    let tty = |fd: i32| unsafe { Stdio::from(OwnedFd::from_raw_fd(libc::dup(fd))) };
    let mut cmd = Command::new(root().join("deploy/lnt"));
    cmd.args(train_args(d, &["--steps", "100000", "--actors", "2"]))
        .env("LNT_SKIP_BUILD", "1")
        .stdin(tty(slave))
        .stdout(tty(slave))
        .stderr(tty(slave));
    // SAFETY: setsid, ioctl and signal are async-signal-safe; the child makes the terminal its
    // own controlling terminal, and starts with every signal's default action, as a login
    // shell on a new terminal does.
    unsafe {
        cmd.pre_exec(|| {
            if libc::setsid() < 0 || libc::ioctl(0, libc::TIOCSCTTY, 0) < 0 {
                return Err(std::io::Error::last_os_error());
            }
            default_signals();
            Ok(())
        });
    }
    let mut child = cmd.spawn().expect("deploy/lnt starts on the terminal");
    // SAFETY: closes this process's copy of the slave side; the child has its own.
    unsafe { libc::close(slave) };
    // Someone reads the terminal until it is closed, as a terminal window does.
    let hang_up = Arc::new(AtomicBool::new(false));
    let reader = {
        let hang_up = hang_up.clone();
        std::thread::spawn(move || {
            let mut seen = Vec::new();
            let mut buf = [0u8; 4096];
            while !hang_up.load(Ordering::SeqCst) {
                let mut p = libc::pollfd {
                    fd: master,
                    events: libc::POLLIN,
                    revents: 0,
                };
                // SAFETY: one valid pollfd; `master` stays open until this thread closes it.
                if unsafe { libc::poll(&mut p, 1, 50) } > 0 {
                    // SAFETY: reads into a buffer of the length given.
                    let n = unsafe { libc::read(master, buf.as_mut_ptr().cast(), buf.len()) };
                    if n <= 0 {
                        break;
                    }
                    seen.extend_from_slice(&buf[..n as usize]);
                }
            }
            // SAFETY: the last descriptor of the master side: the kernel hangs the terminal up.
            unsafe { libc::close(master) };
            String::from_utf8_lossy(&seen).into_owned()
        })
    };
    wait_for_actors(&dir, 2);
    hang_up.store(true, Ordering::SeqCst);
    let shown = reader.join().unwrap();
    let started = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "the run did not stop: {shown}"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    assert_eq!(
        status.code(),
        Some(130),
        "{status:?} (signal {:?}); it showed: {shown}",
        status.signal()
    );
    assert_stopped_and_saved(&dir, "SIGHUP");
    assert_nothing_left(&dir, &before);

    // SIGQUIT (Ctrl-\) reaches the whole process group.
    let dir = scratch("sigquit");
    let d = dir.to_str().unwrap();
    let mut cmd = Command::new(root().join("deploy/lnt"));
    cmd.args(train_args(d, &["--steps", "100000", "--actors", "2"]))
        .env("LNT_SKIP_BUILD", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .process_group(0);
    // SAFETY: signal is async-signal-safe.
    unsafe {
        cmd.pre_exec(|| {
            default_signals();
            Ok(())
        });
    }
    let child = cmd.spawn().expect("deploy/lnt starts");
    wait_for_actors(&dir, 2);
    send_signal("-QUIT", &format!("-{}", child.id()));
    let out = child.wait_with_output().expect("deploy/lnt ends");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("--resume"), "says how to go on: {err}");
    assert_stopped_and_saved(&dir, "SIGQUIT");
    assert_nothing_left(&dir, &before);
}

#[test]
fn cleanup_removes_what_a_killed_learner_left_and_says_so() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = scratch("cleanup");
    let before = shm_files();
    let mut learner = ready_learner(&dir.join("run"), &dir.join("launch"), &[]);
    send_signal("-9", &learner.id().to_string());
    let _ = learner.wait();
    let left: Vec<String> = shm_files().difference(&before).cloned().collect();
    assert!(!left.is_empty(), "a killed learner leaves its shared memory");
    let config = std::fs::read_to_string(dir.join("run/config.toml")).unwrap();
    let name = config
        .lines()
        .find_map(|l| l.strip_prefix("name = "))
        .expect("the run's name")
        .trim_matches('"')
        .to_string();
    let out = deploy(&["cleanup"]);
    assert_eq!(out.status.code(), Some(0));
    let text = stdout(&out);
    assert!(text.contains("removed what") && text.contains(&name), "{text}");
    let still: Vec<&String> = left.iter().filter(|f| shm_files().contains(*f)).collect();
    assert!(still.is_empty(), "removed: {still:?}");
    let again = deploy(&["cleanup"]);
    assert!(
        stdout(&again).contains("nothing to clean up"),
        "{}",
        stdout(&again)
    );
}
