//! A termination request reaches every wait of a process, not only the first that looks: an
//! in-process run has several nodes and loops, and iceoryx2 reports a request once. A test binary
//! of its own, since it sends SIGINT to its process.

use iceoryx2::prelude::*;
use lnt_shared::ipc;
use std::time::Duration;

#[test]
fn sigint_stops_every_wait_of_the_process() {
    ipc::quiet_logs();
    let a = NodeBuilder::new().create::<local::Service>().expect("a node");
    let b = NodeBuilder::new().create::<local::Service>().expect("a node");
    // The first waits install iceoryx2's handler; nothing is requested yet.
    assert_eq!(ipc::wait(&a, Duration::ZERO), Ok(()));
    assert_eq!(ipc::wait(&b, Duration::ZERO), Ok(()));
    assert!(!ipc::termination_requested());
    // SAFETY: raise sends a signal to this process, whose SIGINT handler iceoryx2 installed.
    assert_eq!(unsafe { libc::raise(libc::SIGINT) }, 0);
    assert_eq!(ipc::wait(&a, Duration::ZERO), Err(ipc::Stopped));
    // iceoryx2 has forgotten the request; the other node's loop must still see it.
    assert_eq!(ipc::wait(&b, Duration::from_millis(1)), Err(ipc::Stopped));
    assert!(ipc::termination_requested());
}
