//! The variable client: follows the learner's parameter snapshots (latest value), refusing any
//! whose layout differs from the one this actor was built for.

use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::service::Service;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use lnt_shared::cli::Failure;
use lnt_shared::ipc::IpcError;
use lnt_shared::ipc::messages::SnapshotHeader;

/// The latest snapshot received, copied out of shared memory.
pub struct SnapshotClient<S: Service> {
    subscriber: Subscriber<S, [f32], SnapshotHeader>,
    layout_hash: u64,
    floats: usize,
    header: Option<SnapshotHeader>,
    params: Vec<f32>,
}

impl<S: Service> SnapshotClient<S> {
    /// Follows snapshots of `floats` parameters with the given layout hash.
    pub fn new(
        factory: &PortFactory<S, [f32], SnapshotHeader>,
        layout_hash: u64,
        floats: usize,
    ) -> Result<Self, IpcError> {
        let subscriber = factory
            .subscriber_builder()
            .create()
            .map_err(|e| IpcError(format!("cannot subscribe to snapshots: {e:?}")))?;
        Ok(SnapshotClient {
            subscriber,
            layout_hash,
            floats,
            header: None,
            params: vec![0.0; floats],
        })
    }

    /// Takes the newest snapshot waiting, if any; returns whether a new one arrived. A snapshot
    /// of another layout is refused with [`Failure::Input`] (the processes were built or
    /// configured differently); a failure to receive is [`Failure::Runtime`].
    pub fn poll(&mut self) -> Result<bool, Failure> {
        let mut fresh = false;
        while let Some(sample) = self
            .subscriber
            .receive()
            .map_err(|e| Failure::Runtime(format!("cannot receive a snapshot: {e:?}")))?
        {
            let h = *sample.user_header();
            if h.layout_hash != self.layout_hash || sample.payload().len() != self.floats {
                return Err(Failure::Input(format!(
                    "snapshot {} has layout {:016x} with {} parameters, this process expects {:016x} with {} (another network size, ensemble or task?)",
                    h.version,
                    h.layout_hash,
                    sample.payload().len(),
                    self.layout_hash,
                    self.floats
                )));
            }
            self.params.copy_from_slice(sample.payload());
            self.header = Some(h);
            fresh = true;
        }
        Ok(fresh)
    }

    /// The header of the latest snapshot, once one has arrived.
    pub fn header(&self) -> Option<&SnapshotHeader> {
        self.header.as_ref()
    }

    /// The parameters of the latest snapshot (zeros before the first).
    pub fn params(&self) -> &[f32] {
        &self.params
    }
}
