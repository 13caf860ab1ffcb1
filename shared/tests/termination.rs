//! Termination signals reach every wait of a process, whatever came after them: an in-process
//! run has several nodes and loops, iceoryx2 reports a request once, and its handlers keep only
//! the last signal (a SIGCONT after a SIGTERM erased it). A test binary of its own, since it
//! sends signals to its process.

use lnt_shared::ipc::{self, RunName};
use std::time::Duration;

#[test]
fn a_termination_signal_stops_every_wait_and_later_signals_do_not_erase_it() {
    ipc::quiet_logs();
    let run = RunName::new("termination-test").unwrap();
    let a = ipc::node::<iceoryx2::prelude::local::Service>(&run, "a").expect("a node");
    let b = ipc::node::<iceoryx2::prelude::local::Service>(&run, "b").expect("a node");
    assert_eq!(ipc::wait(&a, Duration::ZERO), Ok(()));
    // A signal that is not a termination request cuts a wait short without stopping anything.
    // SAFETY: raise sends a signal to this process, which has handlers for both signals sent.
    assert_eq!(unsafe { libc::raise(libc::SIGCONT) }, 0);
    assert_eq!(ipc::wait(&a, Duration::from_millis(1)), Ok(()));
    assert!(!ipc::termination_requested());
    // SAFETY: as above.
    unsafe {
        assert_eq!(libc::raise(libc::SIGTERM), 0);
        assert_eq!(libc::raise(libc::SIGCONT), 0);
    }
    assert_eq!(ipc::wait(&a, Duration::ZERO), Err(ipc::Stopped));
    // The other node's loop sees it too.
    assert_eq!(ipc::wait(&b, Duration::from_millis(1)), Err(ipc::Stopped));
    assert!(ipc::termination_requested());
}
