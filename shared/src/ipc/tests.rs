//! The services over iceoryx2's process-local transport: the same builders, the same semantics.

use super::messages::*;
use super::services::{self, Limits};
use super::*;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use lnt_controller::Counters;

const LIMITS: Limits = Limits { max_actors: 4 };

fn node() -> Node<local::Service> {
    quiet_logs();
    NodeBuilder::new()
        .create::<local::Service>()
        .expect("a local node")
}

fn run(name: &str) -> RunName {
    RunName::new(name).unwrap()
}

#[test]
fn run_names_are_checked() {
    assert!(RunName::new("pusher-lnt_3").is_ok());
    for bad in ["", "Pusher", "a/b", "x y", &"a".repeat(41)] {
        let e = RunName::new(bad).unwrap_err();
        assert!(e.to_string().contains("run name") && e.0 == bad, "{e}");
    }
}

#[test]
fn transition_batches_arrive_whole() {
    let node = node();
    let r = run("t-batches");
    let service = services::transitions(&node, &r, LIMITS).unwrap();
    let subscriber = service.subscriber_builder().create().unwrap();
    let publisher = service.publisher_builder().create().unwrap();
    let mut batch = TransitionBatch {
        actor: 3,
        incarnation: 1,
        len: 2,
        reserved: 0,
        seq: 9,
        obs_dim: 2,
        act_dim: 1,
        counters: Counters::default(),
        ipc_seconds: 0.0,
        busy_seconds: 1.0,
        records: [TransitionRecord::default(); BATCH_LEN],
    };
    batch.records[1].reward_reset = 0.75;
    batch.records[1].flags = flags::RESET_PHASE;
    publisher.send_copy(batch).unwrap();
    let got = subscriber.receive().unwrap().expect("one batch");
    assert_eq!((got.actor, got.len, got.seq), (3, 2, 9));
    assert_eq!(got.records[1].reward_reset, 0.75);
    assert!(subscriber.receive().unwrap().is_none());
}

#[test]
fn a_late_reader_gets_the_latest_snapshot_at_once() {
    let node = node();
    let r = run("t-snapshot");
    let service = services::snapshot(&node, &r, LIMITS).unwrap();
    let publisher = service
        .publisher_builder()
        .initial_max_slice_len(3)
        .create()
        .unwrap();
    for version in 1..=2u64 {
        let mut sample = publisher.loan_slice_uninit(3).unwrap();
        *sample.user_header_mut() = SnapshotHeader {
            version,
            floats: 3,
            ..Default::default()
        };
        let sample = sample.write_from_slice(&[version as f32; 3]);
        sample.send().unwrap();
    }
    let late = service.subscriber_builder().create().unwrap();
    publisher.update_connections().unwrap();
    let got = late
        .receive()
        .unwrap()
        .expect("the history delivers the latest snapshot");
    assert_eq!(got.user_header().version, 2);
    assert_eq!(got.payload(), &[2.0; 3]);
}

#[test]
fn a_service_of_another_layout_is_refused_by_name() {
    let node = node();
    let r = run("t-layout");
    let name: ServiceName = "lnt/t-layout/control".try_into().unwrap();
    let _other = node
        .service_builder(&name)
        .publish_subscribe::<u64>()
        .create()
        .unwrap();
    let Err(e) = services::control(&node, &r, LIMITS) else {
        panic!("another layout must be refused")
    };
    assert!(
        e.0.contains("lnt/t-layout/control") && e.0.contains("layout"),
        "{e}"
    );
}

#[test]
fn hard_reset_requests_get_answers() {
    let node = node();
    let r = run("t-reset");
    let service = services::hard_reset(&node, &r, LIMITS).unwrap();
    let server = service.server_builder().create().unwrap();
    let client = service.client_builder().create().unwrap();
    let pending = client
        .send_copy(HardResetRequest {
            actor: 1,
            reason: 0,
            count: 5,
        })
        .unwrap();
    let request = server.receive().unwrap().expect("a request");
    assert_eq!(request.payload().count, 5);
    request
        .send_copy(HardResetResponse { actor: 1, done: 1 })
        .unwrap();
    let response = pending.receive().unwrap().expect("an answer");
    assert_eq!(response.payload().done, 1);
}
