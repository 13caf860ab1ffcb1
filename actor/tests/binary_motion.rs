//! The `lnt-actor` binary runs with its own allocator (mimalloc, `src/main.rs`); this test, like
//! every library caller, with the system's. The motion must not depend on it: the binary's
//! `bench-envs --digest` equals the digest of the same rollouts stepped here, for every task.

use lnt_actor::bench_envs::motion_digest;
use lnt_envs::task::{self, TASKS, TaskConfig};
use std::process::Command;

#[test]
fn the_binary_steps_every_task_as_the_library_does() {
    let (steps, seed) = (1500, 7);
    let out = Command::new(env!("CARGO_BIN_EXE_lnt-actor"))
        .args(["bench-envs", "--digest", "--steps", &steps.to_string()])
        .args(["--seed", &seed.to_string()])
        .output()
        .expect("lnt-actor runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let line: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON line");
    for name in TASKS {
        let mut env = task::make(name, &TaskConfig::default()).unwrap();
        let here = format!("{:016x}", motion_digest(env.as_mut(), steps, seed));
        assert_eq!(
            line["digest"][name],
            here.as_str(),
            "{name}: the binary moved otherwise"
        );
    }
}
