//! iceoryx2 endpoints: a publish-subscribe service plus an event service of the same name
//! per message type, so subscribers sleep until notified (no polling).
//!
//! Every process opens services with the same quality of service, so whoever comes first
//! creates them and the rest open them: publishers discard rather than wait for a full
//! subscriber (`BackpressureStrategy::DiscardData`), and subscribers' queues overwrite the
//! oldest sample (safe overflow).

use anyhow::{anyhow, Context, Result};
use core::fmt::Debug;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;

/// Queue length of every subscriber (samples); overflow drops the oldest.
pub const SUBSCRIBER_BUFFER: usize = 64;

/// The service type used across processes.
pub type Ipc = ipc::Service;

/// Creates this thread's node, named for diagnostics, after removing the stale resources of
/// processes that died without cleaning up.
pub fn node(name: &str) -> Result<Node<Ipc>> {
    let node_name = NodeName::new(name).map_err(|e| anyhow!("node name `{name}`: {e:?}"))?;
    let node = NodeBuilder::new()
        .name(&node_name)
        .create::<Ipc>()
        .map_err(|e| anyhow!("cannot create iceoryx2 node `{name}`: {e:?}"))?;
    node.try_cleanup_dead_nodes();
    Ok(node)
}

fn service_name(name: &str) -> Result<ServiceName> {
    ServiceName::new(name).map_err(|e| anyhow!("service name `{name}`: {e:?}"))
}

fn pubsub<T: Debug + ZeroCopySend + 'static>(
    node: &Node<Ipc>,
    name: &str,
) -> Result<PubSubFactory<Ipc, T, ()>> {
    node.service_builder(&service_name(name)?)
        .publish_subscribe::<T>()
        .enable_safe_overflow(true)
        .history_size(0)
        .subscriber_max_buffer_size(SUBSCRIBER_BUFFER)
        .subscriber_max_borrowed_samples(4)
        .max_publishers(8)
        .max_subscribers(16)
        .max_nodes(48)
        .open_or_create()
        .map_err(|e| anyhow!("cannot open publish-subscribe service `{name}`: {e:?}"))
}

fn event(
    node: &Node<Ipc>,
    name: &str,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<Ipc>> {
    node.service_builder(&service_name(name)?)
        .event()
        .max_notifiers(16)
        .max_listeners(16)
        .max_nodes(48)
        .open_or_create()
        .map_err(|e| anyhow!("cannot open event service `{name}`: {e:?}"))
}

/// Publishes `T` and notifies the listeners.
pub struct Outbox<T: Debug + ZeroCopySend + 'static> {
    publisher: Publisher<Ipc, T, ()>,
    notifier: Notifier<Ipc>,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Outbox<T> {
    /// Opens (or creates) the service `name` and a publisher on it.
    pub fn open(node: &Node<Ipc>, name: &str) -> Result<Self> {
        let publisher = pubsub::<T>(node, name)?
            .publisher_builder()
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .max_loaned_samples(2)
            .create()
            .map_err(|e| anyhow!("cannot create publisher on `{name}`: {e:?}"))?;
        let notifier = event(node, name)?
            .notifier_builder()
            .create()
            .map_err(|e| anyhow!("cannot create notifier on `{name}`: {e:?}"))?;
        Ok(Self {
            publisher,
            notifier,
        })
    }

    /// Loans a sample, writes `value` into shared memory, sends it and wakes the listeners.
    /// Never blocks: a full subscriber loses its oldest sample.
    pub fn send(&self, value: &T) -> Result<()> {
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| anyhow!("loan failed: {e:?}"))?;
        let sample = sample.write_payload(*value);
        sample.send().map_err(|e| anyhow!("send failed: {e:?}"))?;
        self.notifier
            .notify()
            .map_err(|e| anyhow!("notify failed: {e:?}"))?;
        Ok(())
    }
}

/// Receives `T`; its listener wakes a WaitSet when a publisher notifies.
pub struct Inbox<T: Debug + ZeroCopySend + 'static> {
    subscriber: Subscriber<Ipc, T, ()>,
    /// Attach this to a WaitSet.
    pub listener: Listener<Ipc>,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Inbox<T> {
    /// Opens (or creates) the service `name`, a subscriber and a listener on it.
    pub fn open(node: &Node<Ipc>, name: &str) -> Result<Self> {
        let subscriber = pubsub::<T>(node, name)?
            .subscriber_builder()
            .create()
            .map_err(|e| anyhow!("cannot create subscriber on `{name}`: {e:?}"))?;
        let listener = event(node, name)?
            .listener_builder()
            .create()
            .map_err(|e| anyhow!("cannot create listener on `{name}`: {e:?}"))?;
        Ok(Self {
            subscriber,
            listener,
        })
    }

    /// Consumes pending notifications (call after a WaitSet wake-up).
    pub fn clear_events(&self) {
        let _ = self.listener.try_wait(|_| {});
    }

    /// The next received value, copied out of shared memory.
    pub fn receive(&self) -> Result<Option<T>> {
        let sample = self
            .subscriber
            .receive()
            .map_err(|e| anyhow!("receive failed: {e:?}"))?;
        Ok(sample.map(|s| *s))
    }
}

/// Number of subscribers currently connected to `name` (readiness checks in demo and tests).
pub fn subscriber_count<T: Debug + ZeroCopySend + 'static>(
    node: &Node<Ipc>,
    name: &str,
) -> Result<usize> {
    Ok(pubsub::<T>(node, name)
        .context("readiness check")?
        .dynamic_config()
        .number_of_subscribers())
}

/// Number of publishers currently connected to `name`.
pub fn publisher_count<T: Debug + ZeroCopySend + 'static>(
    node: &Node<Ipc>,
    name: &str,
) -> Result<usize> {
    Ok(pubsub::<T>(node, name)
        .context("readiness check")?
        .dynamic_config()
        .number_of_publishers())
}

/// Whether SIGINT or SIGTERM was received (iceoryx2 installs the handlers).
pub fn termination_requested(node: &Node<Ipc>) -> bool {
    node.wait(core::time::Duration::ZERO).is_err()
}
