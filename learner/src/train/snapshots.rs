//! The snapshot publisher: the learner's side of `lnt/<run>/snapshot`. A snapshot is the forward
//! agent's actor and the whole reset agent (and fall agent) in one flat `[f32]` (`lnt_nn::snapshot`), published
//! as the latest value every `snapshot_every` updates of the pacing agent; actors and the
//! evaluator read the newest one whenever they look (see `docs/design/snapshot.md`).

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::service::Service;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use lnt_nn::snapshot::SnapshotLayout;
use lnt_shared::ipc::IpcError;
use lnt_shared::ipc::messages::SnapshotHeader;

/// Publishes the learner's snapshots and keeps the latest.
pub struct SnapshotPublisher<S: Service> {
    publisher: Publisher<S, [f32], SnapshotHeader>,
    layout: SnapshotLayout,
    every: u64,
    latest: Vec<f32>,
    version: u64,
    since: u64,
}

impl<S: Service> SnapshotPublisher<S> {
    /// A publisher of snapshots of `layout`, one every `every` counted updates.
    pub fn new(
        factory: &PortFactory<S, [f32], SnapshotHeader>,
        layout: SnapshotLayout,
        every: u64,
    ) -> Result<Self, IpcError> {
        let publisher = factory
            .publisher_builder()
            .initial_max_slice_len(layout.floats())
            .max_loaned_samples(1)
            .create()
            .map_err(|e| IpcError(format!("cannot publish snapshots: {e:?}")))?;
        Ok(SnapshotPublisher {
            publisher,
            layout,
            every,
            latest: vec![0.0; layout.floats()],
            version: 0,
            since: 0,
        })
    }

    /// The latest snapshot and its version.
    pub fn latest(&self) -> (&[f32], u64) {
        (&self.latest, self.version)
    }

    /// Continues the versions of a resumed run: the next snapshot is `version + 1`.
    pub fn set_version(&mut self, version: u64) {
        self.version = version;
    }

    /// Counts one update of the pacing agent; whether a snapshot is due.
    pub fn count_update(&mut self) -> bool {
        self.since += 1;
        self.since >= self.every
    }

    /// Publishes `snapshot` (of the publisher's layout) as the next version. `learner_updates`
    /// and `env_steps` go into the header.
    pub fn publish(
        &mut self,
        snapshot: &[f32],
        learner_updates: u64,
        env_steps: u64,
    ) -> Result<(), IpcError> {
        self.latest.copy_from_slice(snapshot);
        self.version += 1;
        self.since = 0;
        let mut sample = self
            .publisher
            .loan_slice_uninit(self.latest.len())
            .map_err(|e| IpcError(format!("cannot loan a snapshot: {e:?}")))?;
        *sample.user_header_mut() = SnapshotHeader {
            version: self.version,
            learner_updates,
            env_steps,
            layout_hash: self.layout.hash(),
            floats: self.latest.len() as u64,
        };
        sample
            .write_from_slice(&self.latest)
            .send()
            .map_err(|e| IpcError(format!("cannot send a snapshot: {e:?}")))?;
        Ok(())
    }

    /// Hands the latest snapshot to readers that connected since the last look (a late or
    /// restarted actor gets it at once).
    pub fn update_connections(&self) -> Result<(), IpcError> {
        self.publisher
            .update_connections()
            .map_err(|e| IpcError(format!("snapshot connections: {e:?}")))
    }
}
