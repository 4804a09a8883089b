//! Pinpoint's iceoryx2 contract, for every process that talks to it (the daemon's
//! processes, the benchmarks, and any third-party process): the message types' services
//! (`PREFIX/pen`, `PREFIX/object_pose`, `PREFIX/preview`, `PREFIX/command`, `PREFIX/taught`,
//! [`ServiceNames`]), the quality of service every peer must open them with ([`qos`]), and
//! the endpoints: a publish-subscribe service plus an event service of the same name per
//! message type, so subscribers sleep until notified (no polling).
//!
//! Whoever comes first creates a service and the rest open it. Publishers discard rather
//! than wait for a full subscriber (`BackpressureStrategy::DiscardData`) and subscribers'
//! queues overwrite the oldest sample (safe overflow). iceoryx2 refuses to open an existing
//! service whose limits are smaller than requested: [`IpcError::Mismatch`] names the
//! setting and the fix.

#![deny(missing_docs)]
#![warn(unreachable_pub)]

use core::fmt::Debug;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::{EventOpenError, EventOpenOrCreateError};
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;

pub mod hop;
mod janitor;
mod services;

pub use janitor::Janitor;

pub use services::{ServiceNames, DEFAULT_PREFIX};

/// The quality of service of every Pinpoint service. A process that opens one of the
/// services with other values is refused by iceoryx2 (or refuses the next peer), so these
/// are part of the contract; the C header `shm-types/include/pinpoint.h` and the README
/// repeat them.
pub mod qos {
    /// Samples a subscriber's queue holds; overflow drops the oldest.
    pub const SUBSCRIBER_BUFFER: usize = 64;
    /// Samples a late subscriber gets from the past: none (a preview of an old pen sample
    /// is wrong).
    pub const HISTORY: usize = 0;
    /// Samples a subscriber may hold borrowed at once.
    pub const SUBSCRIBER_BORROWED: usize = 4;
    /// Samples a publisher may hold loaned at once.
    pub const PUBLISHER_LOANED: usize = 2;
    /// Publishers per service.
    pub const MAX_PUBLISHERS: usize = 8;
    /// Subscribers per service.
    pub const MAX_SUBSCRIBERS: usize = 16;
    /// Nodes (processes or threads) per service.
    pub const MAX_NODES: usize = 48;
    /// Notifiers per event service.
    pub const MAX_NOTIFIERS: usize = 16;
    /// Listeners per event service.
    pub const MAX_LISTENERS: usize = 16;
}

/// The service type used across processes.
pub type Ipc = ipc::Service;

/// Errors of the iceoryx2 endpoints; each names the service.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// A node or service name iceoryx2 does not accept.
    #[error("`{name}` is not a valid iceoryx2 name: {reason}")]
    Name {
        /// The name.
        name: String,
        /// iceoryx2's reason.
        reason: String,
    },
    /// The service exists with settings this process cannot use.
    #[error("service `{service}` exists with a smaller or other {setting} than Pinpoint's ({expected}); {fix}")]
    Mismatch {
        /// The service.
        service: String,
        /// The setting that does not match.
        setting: &'static str,
        /// Pinpoint's value of it.
        expected: String,
        /// What to do.
        fix: &'static str,
    },
    /// Any other iceoryx2 failure.
    #[error("{what} `{service}`: {reason}")]
    Iceoryx {
        /// What was attempted.
        what: &'static str,
        /// The service (or node).
        service: String,
        /// iceoryx2's error.
        reason: String,
    },
    /// A helper thread (the [`Janitor`]) could not be started.
    #[error("cannot start thread `{name}`: {reason}")]
    Thread {
        /// The thread's name.
        name: String,
        /// Why.
        reason: String,
    },
}

/// What to do when another process created a service with other settings.
const MISMATCH_FIX: &str = "a process that opened it first with other settings (iceoryx2 defaults, say) holds it: open it with the values of `pinpoint_ipc::qos` (README, \"IPC contract\"), or stop that process so the service is recreated";

fn mismatch(service: &str, setting: &'static str, expected: String) -> IpcError {
    IpcError::Mismatch {
        service: service.to_string(),
        setting,
        expected,
        fix: MISMATCH_FIX,
    }
}

fn iceoryx(what: &'static str, service: &str, reason: impl Debug) -> IpcError {
    IpcError::Iceoryx {
        what,
        service: service.to_string(),
        reason: format!("{reason:?}"),
    }
}

/// Explains a publish-subscribe open failure, naming the setting where one does not match.
fn pubsub_error(service: &str, e: PublishSubscribeOpenOrCreateError) -> IpcError {
    use PublishSubscribeOpenError as E;
    let PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(open) = e else {
        return iceoryx("cannot open publish-subscribe service", service, e);
    };
    match open {
        E::IncompatibleTypes => mismatch(
            service,
            "message type",
            "the type of `shm_types` at this MESSAGE_VERSION".into(),
        ),
        E::DoesNotSupportRequestedMinBufferSize => mismatch(
            service,
            "subscriber buffer",
            qos::SUBSCRIBER_BUFFER.to_string(),
        ),
        E::DoesNotSupportRequestedMinHistorySize => {
            mismatch(service, "history size", qos::HISTORY.to_string())
        }
        E::DoesNotSupportRequestedMinSubscriberBorrowedSamples => mismatch(
            service,
            "subscriber borrowed samples",
            qos::SUBSCRIBER_BORROWED.to_string(),
        ),
        E::DoesNotSupportRequestedAmountOfPublishers => mismatch(
            service,
            "maximum of publishers",
            qos::MAX_PUBLISHERS.to_string(),
        ),
        E::DoesNotSupportRequestedAmountOfSubscribers => mismatch(
            service,
            "maximum of subscribers",
            qos::MAX_SUBSCRIBERS.to_string(),
        ),
        E::DoesNotSupportRequestedAmountOfNodes => {
            mismatch(service, "maximum of nodes", qos::MAX_NODES.to_string())
        }
        E::IncompatibleOverflowBehavior => mismatch(
            service,
            "overflow behaviour",
            "safe overflow (the oldest sample is dropped)".into(),
        ),
        other => iceoryx("cannot open publish-subscribe service", service, other),
    }
}

/// Explains an event open failure, naming the setting where one does not match.
fn event_error(service: &str, e: EventOpenOrCreateError) -> IpcError {
    use EventOpenError as E;
    let EventOpenOrCreateError::EventOpenError(open) = e else {
        return iceoryx("cannot open event service", service, e);
    };
    match open {
        E::DoesNotSupportRequestedAmountOfNotifiers => mismatch(
            service,
            "maximum of notifiers",
            qos::MAX_NOTIFIERS.to_string(),
        ),
        E::DoesNotSupportRequestedAmountOfListeners => mismatch(
            service,
            "maximum of listeners",
            qos::MAX_LISTENERS.to_string(),
        ),
        E::DoesNotSupportRequestedAmountOfNodes => {
            mismatch(service, "maximum of nodes", qos::MAX_NODES.to_string())
        }
        other => iceoryx("cannot open event service", service, other),
    }
}

/// Creates this thread's node, named for diagnostics, after removing the stale resources of
/// processes that died without cleaning up.
pub fn node(name: &str) -> Result<Node<Ipc>, IpcError> {
    let node_name = NodeName::new(name).map_err(|e| IpcError::Name {
        name: name.to_string(),
        reason: format!("{e:?}"),
    })?;
    let node = NodeBuilder::new()
        .name(&node_name)
        .create::<Ipc>()
        .map_err(|e| iceoryx("cannot create iceoryx2 node", name, e))?;
    node.try_cleanup_dead_nodes();
    Ok(node)
}

fn service_name(name: &str) -> Result<ServiceName, IpcError> {
    ServiceName::new(name).map_err(|e| IpcError::Name {
        name: name.to_string(),
        reason: format!("{e:?}"),
    })
}

fn pubsub<T: Debug + ZeroCopySend + 'static>(
    node: &Node<Ipc>,
    name: &str,
) -> Result<PubSubFactory<Ipc, T, ()>, IpcError> {
    node.service_builder(&service_name(name)?)
        .publish_subscribe::<T>()
        .enable_safe_overflow(true)
        .history_size(qos::HISTORY)
        .subscriber_max_buffer_size(qos::SUBSCRIBER_BUFFER)
        .subscriber_max_borrowed_samples(qos::SUBSCRIBER_BORROWED)
        .max_publishers(qos::MAX_PUBLISHERS)
        .max_subscribers(qos::MAX_SUBSCRIBERS)
        .max_nodes(qos::MAX_NODES)
        .open_or_create()
        .map_err(|e| pubsub_error(name, e))
}

fn event(
    node: &Node<Ipc>,
    name: &str,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<Ipc>, IpcError> {
    node.service_builder(&service_name(name)?)
        .event()
        .max_notifiers(qos::MAX_NOTIFIERS)
        .max_listeners(qos::MAX_LISTENERS)
        .max_nodes(qos::MAX_NODES)
        .open_or_create()
        .map_err(|e| event_error(name, e))
}

/// Publishes `T` and notifies the listeners.
pub struct Outbox<T: Debug + ZeroCopySend + 'static> {
    publisher: Publisher<Ipc, T, ()>,
    notifier: Notifier<Ipc>,
    service: String,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Outbox<T> {
    /// Opens (or creates) the service `name` and a publisher on it.
    pub fn open(node: &Node<Ipc>, name: &str) -> Result<Self, IpcError> {
        let publisher = pubsub::<T>(node, name)?
            .publisher_builder()
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .max_loaned_samples(qos::PUBLISHER_LOANED)
            .create()
            .map_err(|e| iceoryx("cannot create a publisher on", name, e))?;
        let notifier = event(node, name)?
            .notifier_builder()
            .create()
            .map_err(|e| iceoryx("cannot create a notifier on", name, e))?;
        Ok(Self {
            publisher,
            notifier,
            service: name.to_string(),
        })
    }

    /// Loans a sample, writes `value` into shared memory, sends it and wakes the listeners.
    /// Never blocks: a full subscriber loses its oldest sample.
    pub fn send(&self, value: &T) -> Result<(), IpcError> {
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| iceoryx("cannot loan a sample of", &self.service, e))?;
        let sample = sample.write_payload(*value);
        sample
            .send()
            .map_err(|e| iceoryx("cannot send on", &self.service, e))?;
        self.notifier
            .notify()
            .map_err(|e| iceoryx("cannot notify on", &self.service, e))?;
        Ok(())
    }
}

/// Receives `T`; its listener wakes a WaitSet when a publisher notifies.
pub struct Inbox<T: Debug + ZeroCopySend + 'static> {
    samples: PolledInbox<T>,
    /// Attach this to a WaitSet.
    pub listener: Listener<Ipc>,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Inbox<T> {
    /// Opens (or creates) the service `name`, a subscriber and a listener on it.
    pub fn open(node: &Node<Ipc>, name: &str) -> Result<Self, IpcError> {
        let samples = PolledInbox::open(node, name)?;
        let listener = event(node, name)?
            .listener_builder()
            .create()
            .map_err(|e| iceoryx("cannot create a listener on", name, e))?;
        Ok(Self { samples, listener })
    }

    /// Consumes pending notifications (call after a WaitSet wake-up).
    pub fn clear_events(&self) {
        let _ = self.listener.try_wait(|_| {});
    }

    /// The next received value, copied out of shared memory.
    pub fn receive(&self) -> Result<Option<T>, IpcError> {
        self.samples.receive()
    }
}

/// Receives `T` without a listener: no publisher wakes its process, which reads it when
/// something else wakes it (a consumer that only counts or displays a service's samples
/// spares the publisher a notification per sample and itself a wake-up). Holds at most
/// [`qos::SUBSCRIBER_BUFFER`] samples; older ones are lost when it is read less often.
pub struct PolledInbox<T: Debug + ZeroCopySend + 'static> {
    subscriber: Subscriber<Ipc, T, ()>,
    service: String,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> PolledInbox<T> {
    /// Opens (or creates) the service `name` and a subscriber on it.
    pub fn open(node: &Node<Ipc>, name: &str) -> Result<Self, IpcError> {
        let subscriber = pubsub::<T>(node, name)?
            .subscriber_builder()
            .create()
            .map_err(|e| iceoryx("cannot create a subscriber on", name, e))?;
        Ok(Self {
            subscriber,
            service: name.to_string(),
        })
    }

    /// The next received value, copied out of shared memory.
    pub fn receive(&self) -> Result<Option<T>, IpcError> {
        let sample = self
            .subscriber
            .receive()
            .map_err(|e| iceoryx("cannot receive on", &self.service, e))?;
        Ok(sample.map(|s| *s))
    }
}

/// Number of subscribers currently connected to `name` (readiness checks in demo and tests).
pub fn subscriber_count<T: Debug + ZeroCopySend + 'static>(
    node: &Node<Ipc>,
    name: &str,
) -> Result<usize, IpcError> {
    Ok(pubsub::<T>(node, name)?
        .dynamic_config()
        .number_of_subscribers())
}

/// Number of publishers currently connected to `name`.
pub fn publisher_count<T: Debug + ZeroCopySend + 'static>(
    node: &Node<Ipc>,
    name: &str,
) -> Result<usize, IpcError> {
    Ok(pubsub::<T>(node, name)?
        .dynamic_config()
        .number_of_publishers())
}

/// Whether SIGINT or SIGTERM was received (iceoryx2 installs the handlers).
pub fn termination_requested(node: &Node<Ipc>) -> bool {
    node.wait(core::time::Duration::ZERO).is_err()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_c_header_states_the_same_quality_of_service() {
        let header = include_str!("../../shm-types/include/pinpoint.h");
        let define = |name: &str| -> usize {
            let key = format!("#define PINPOINT_QOS_{name} ");
            let line = header
                .lines()
                .find(|l| l.starts_with(&key))
                .unwrap_or_else(|| panic!("{key} missing from pinpoint.h"));
            line[key.len()..].trim().parse().unwrap()
        };
        assert_eq!(define("SUBSCRIBER_BUFFER"), qos::SUBSCRIBER_BUFFER);
        assert_eq!(define("HISTORY"), qos::HISTORY);
        assert_eq!(define("SUBSCRIBER_BORROWED"), qos::SUBSCRIBER_BORROWED);
        assert_eq!(define("PUBLISHER_LOANED"), qos::PUBLISHER_LOANED);
        assert_eq!(define("MAX_PUBLISHERS"), qos::MAX_PUBLISHERS);
        assert_eq!(define("MAX_SUBSCRIBERS"), qos::MAX_SUBSCRIBERS);
        assert_eq!(define("MAX_NODES"), qos::MAX_NODES);
        assert_eq!(define("MAX_NOTIFIERS"), qos::MAX_NOTIFIERS);
        assert_eq!(define("MAX_LISTENERS"), qos::MAX_LISTENERS);
    }

    #[test]
    fn a_service_created_with_other_settings_is_named_with_the_fix() {
        let node = node("pinpoint-ipc-test").unwrap();
        let name = format!("pinpoint-ipc-test-{}/preview", std::process::id());
        // A third-party process that came first with Pinpoint's limits but iceoryx2's default
        // buffer of 2 samples.
        let _theirs = node
            .service_builder(&service_name(&name).unwrap())
            .publish_subscribe::<shm_types::GraspPreview>()
            .enable_safe_overflow(true)
            .subscriber_max_buffer_size(2)
            .subscriber_max_borrowed_samples(qos::SUBSCRIBER_BORROWED)
            .max_publishers(qos::MAX_PUBLISHERS)
            .max_subscribers(qos::MAX_SUBSCRIBERS)
            .max_nodes(qos::MAX_NODES)
            .create()
            .unwrap();
        let e = Inbox::<shm_types::GraspPreview>::open(&node, &name)
            .err()
            .expect("a mismatched service is refused");
        let text = e.to_string();
        assert!(matches!(e, IpcError::Mismatch { .. }), "{text}");
        assert!(
            text.contains(&name) && text.contains("subscriber buffer") && text.contains("64"),
            "{text}"
        );
        assert!(text.contains("pinpoint_ipc::qos"), "{text}");
        // With iceoryx2's defaults everywhere, the first setting that does not fit is named.
        let other = format!("pinpoint-ipc-test-{}/pen", std::process::id());
        let _defaults = node
            .service_builder(&service_name(&other).unwrap())
            .publish_subscribe::<shm_types::PenSample>()
            .create()
            .unwrap();
        let e = Outbox::<shm_types::PenSample>::open(&node, &other)
            .err()
            .expect("a service with iceoryx2's defaults is refused");
        assert!(matches!(e, IpcError::Mismatch { .. }), "{e}");
    }
}
