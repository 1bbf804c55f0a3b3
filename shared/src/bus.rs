//! Typed ports over iceoryx2: one domain per run (a file prefix derived from the run id), every
//! topic a publish-subscribe service plus an event service of the same name, created by the
//! orchestrator with attributes (protocol version, scenario hash) that every opener must match.
//!
//! Generic over the iceoryx2 service type: `ipc::Service` between processes, `local::Service`
//! when tests run the whole pipeline as threads of one process.
//!
//! Also where a domain's files lie and how they are removed once its nodes are gone; when that
//! happens is the orchestrator's to decide (`boidspe_orchestrator::cleanup`).

use std::fmt::Debug;
use std::path::{Path, PathBuf};
use std::time::Duration;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use iceoryx2::service::attribute::{AttributeKey, AttributeValue};
use iceoryx2::service::port_factory::{event, publish_subscribe};

use crate::hash::fnv1a;
use crate::messages::{ATTR_PROTOCOL, ATTR_SCENARIO, Channel, PROTOCOL_VERSION};

#[derive(Debug, thiserror::Error)]
pub enum BusError {
    #[error("iceoryx2: {what} `{topic}`: {detail}")]
    Service { what: &'static str, topic: String, detail: String },
    #[error("iceoryx2: {0}")]
    Node(String),
}

fn err(what: &'static str, channel: &Channel) -> impl FnOnce(&dyn Debug) -> BusError {
    let topic = channel.to_string();
    move |e| BusError::Service { what, topic, detail: format!("{e:?}") }
}

/// The iceoryx2 configuration of run `run_id`: its own file prefix, so that runs never meet.
pub fn domain_config(run_id: &str) -> Config {
    prefix_config(&domain_prefix(run_id))
}

/// The iceoryx2 configuration of the domain whose files start with `prefix` (a
/// [`domain_prefix`]).
pub fn prefix_config(prefix: &str) -> Config {
    let mut config = Config::default();
    config.global.prefix = FileName::new(prefix.as_bytes()).expect("a short ASCII prefix is a valid file name");
    config
}

/// The prefix of every file a run leaves in `/dev/shm` and iceoryx2's folders.
pub fn domain_prefix(run_id: &str) -> String {
    format!("{DOMAIN_MARK}{:016x}_", fnv1a(run_id.as_bytes()))
}

/// How every run's domain prefix begins: `bpe_`, 16 hex digits, `_`.
pub const DOMAIN_MARK: &str = "bpe_";

/// The domain prefix a file name begins with, if it is one of a run's.
pub fn prefix_of(file_name: &str) -> Option<&str> {
    let hex = file_name.strip_prefix(DOMAIN_MARK)?.get(..17)?;
    (hex.ends_with('_') && hex[..16].bytes().all(|b| b.is_ascii_hexdigit()))
        .then(|| &file_name[..DOMAIN_MARK.len() + 17])
}

/// Where iceoryx2 keeps files besides `/dev/shm`.
const ICEORYX2_ROOT: &str = "/tmp/iceoryx2";

/// Files whose name starts with `prefix`, under `dir`, recursively.
fn collect(dir: &Path, prefix: &str, found: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let path = entry.path();
        if entry.file_name().to_string_lossy().starts_with(prefix) {
            found.push(path);
        } else if entry.file_type().is_ok_and(|t| t.is_dir()) {
            collect(&path, prefix, found);
        }
    }
}

/// Files whose name starts with `prefix` (a [`domain_prefix`], or [`DOMAIN_MARK`] for every
/// run's) in `/dev/shm` and iceoryx2's folder.
pub fn domain_files(prefix: &str) -> Vec<PathBuf> {
    let mut found = Vec::new();
    for root in [Path::new("/dev/shm"), Path::new(ICEORYX2_ROOT)] {
        collect(root, prefix, &mut found);
    }
    found
}

/// Removes the stale resources of the domain's dead nodes (through iceoryx2), then its remaining
/// files, among them the global management segment, which iceoryx2 0.10 creates once per domain
/// and never removes; returns the files it had to remove by hand. Only once no node of the domain
/// is alive.
pub fn remove_domain(prefix: &str) -> Vec<PathBuf> {
    let _ = Node::<ipc::Service>::list(&prefix_config(prefix), |state| {
        if let NodeState::Dead(dead) = state {
            let _ = dead.try_remove_stale_resources();
        }
        CallbackProgression::Continue
    });
    let stray = domain_files(prefix);
    for path in &stray {
        let _ = if path.is_dir() { std::fs::remove_dir_all(path) } else { std::fs::remove_file(path) };
    }
    stray
}

/// How many of each port a run has: every count follows from the number of agents and of
/// rollout pipelines.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Topology {
    /// UAVs per arena; one policy process each, in each pipeline.
    pub agents: usize,
    /// Rollout pipelines (physics, controller and policies each), feeding the one learner.
    pub pipelines: usize,
}

impl Topology {
    /// (publishers, subscribers) of a topic: one publisher each; the frame reaches every policy
    /// and the controller of its pipeline, episodes the orchestrator and the learner, control
    /// every stage (the learner included), a role's weights each of its policies in every
    /// pipeline.
    ///
    /// A topic that crosses hosts has room for the link's ports as well: its bridge's publisher
    /// and subscriber (and on control the link's own subscriber, which tells it the run ends).
    fn ports(&self, channel: &Channel) -> (usize, usize) {
        let (n, p) = (self.agents, self.pipelines);
        let (publishers, subscribers) = match channel.topic.name {
            t if t == crate::messages::FRAME.name => (1, n + 1),
            t if t == crate::messages::EPISODE.name => (1, 2),
            t if t == crate::messages::CONTROL.name => (1, p * (n + 2) + 1),
            t if t == crate::messages::WEIGHTS.name => (1, p * n),
            _ => (1, 1),
        };
        match crate::messages::CROSSES_HOSTS.iter().any(|t| t.name == channel.topic.name) {
            true => (publishers + 1, subscribers + 2),
            false => (publishers, subscribers),
        }
    }

    /// The orchestrator, the learner, physics, the controller and the policies of each pipeline,
    /// and the link of a run split across hosts.
    fn nodes(&self) -> usize {
        self.pipelines * (self.agents + 2) + 3
    }
}

/// One process's (or thread's) attachment to a run's domain.
pub struct Bus<S: Service> {
    node: Node<S>,
    topology: Topology,
    scenario_hash: u64,
    /// The pipeline whose services a [`Scope::Pipeline`](crate::messages::Scope) channel that names none opens.
    pipeline: u32,
}

impl<S: Service> Bus<S> {
    /// Joins run `run_id` as node `name`. `scenario_hash` is [`fnv1a`] of the resolved scenario.
    pub fn join(run_id: &str, name: &str, topology: Topology, scenario_hash: u64) -> Result<Self, BusError> {
        let config = domain_config(run_id);
        let node_name = NodeName::new(name).map_err(|e| BusError::Node(format!("node name `{name}`: {e:?}")))?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(&config)
            .create::<S>()
            .map_err(|e| BusError::Node(format!("cannot create node `{name}`: {e:?}")))?;
        Ok(Self { node, topology, scenario_hash, pipeline: 0 })
    }

    /// This attachment as a stage of pipeline `pipeline` (0 unless told).
    pub fn in_pipeline(self, pipeline: u32) -> Self {
        Self { pipeline, ..self }
    }

    fn service_name(channel: &Channel) -> Result<ServiceName, BusError> {
        ServiceName::new(&channel.to_string()).map_err(|e| err("invalid service name", channel)(&e))
    }

    /// The attributes every service of the run carries: protocol version and scenario hash.
    fn attribute_pairs(&self) -> Result<[(AttributeKey, AttributeValue); 2], BusError> {
        let map = |e: &dyn Debug| BusError::Node(format!("attribute: {e:?}"));
        let pair = |key: &str, value: &str| -> Result<(AttributeKey, AttributeValue), BusError> {
            Ok((key.try_into().map_err(|e| map(&e))?, value.try_into().map_err(|e| map(&e))?))
        };
        Ok([
            pair(ATTR_PROTOCOL, &PROTOCOL_VERSION.to_string())?,
            pair(ATTR_SCENARIO, &format!("{:016x}", self.scenario_hash))?,
        ])
    }

    /// What a creator defines.
    fn attributes(&self) -> Result<AttributeSpecifier, BusError> {
        self.attribute_pairs()?.iter().try_fold(AttributeSpecifier::new(), |spec, (key, value)| {
            spec.define(key, value).map_err(|e| BusError::Node(format!("attribute: {e:?}")))
        })
    }

    /// What an opener requires.
    fn verifier(&self) -> Result<AttributeVerifier, BusError> {
        self.attribute_pairs()?.iter().try_fold(AttributeVerifier::new(), |verifier, (key, value)| {
            verifier.require(key, value).map_err(|e| BusError::Node(format!("attribute: {e:?}")))
        })
    }

    fn pubsub<P: Debug + IceoryxSend + ?Sized, H: Debug + ZeroCopySend>(
        &self,
        channel: &Channel,
    ) -> Result<iceoryx2::service::builder::publish_subscribe::Builder<P, H, S>, BusError> {
        let (publishers, subscribers) = self.topology.ports(channel);
        let topic = channel.topic;
        Ok(self
            .node
            .service_builder(&Self::service_name(channel)?)
            .publish_subscribe::<P>()
            .user_header::<H>()
            .enable_safe_overflow(true)
            .subscriber_max_buffer_size(topic.buffer)
            .history_size(topic.history)
            .max_publishers(publishers)
            .max_subscribers(subscribers)
            .max_nodes(self.topology.nodes()))
    }

    fn event(&self, channel: &Channel) -> Result<iceoryx2::service::builder::event::Builder<S>, BusError> {
        let (notifiers, listeners) = self.topology.ports(channel);
        Ok(self
            .node
            .service_builder(&Self::service_name(channel)?)
            .event()
            .max_notifiers(notifiers)
            .max_listeners(listeners)
            .max_nodes(self.topology.nodes()))
    }

    /// Creates a topic whose samples are a slice of `T` after a header `H` (the orchestrator
    /// does this for every topic before any process starts).
    pub fn create_slice_topic<H, T>(&self, channel: impl Into<Channel>) -> Result<TopicOwner<S, [T], H>, BusError>
    where
        H: Debug + ZeroCopySend,
        T: Debug + ZeroCopySend + 'static,
    {
        let (channel, attributes) = (channel.into().resolved(self.pipeline), self.attributes()?);
        let topic = &channel;
        Ok(TopicOwner {
            pubsub: self
                .pubsub::<[T], H>(topic)?
                .create_with_attributes(&attributes)
                .map_err(|e| err("cannot create", topic)(&e))?,
            event: self
                .event(topic)?
                .create_with_attributes(&attributes)
                .map_err(|e| err("cannot create event", topic)(&e))?,
        })
    }

    /// Creates a topic whose samples are one `T`.
    pub fn create_topic<T: Debug + ZeroCopySend + 'static>(
        &self,
        channel: impl Into<Channel>,
    ) -> Result<TopicOwner<S, T, ()>, BusError> {
        let (channel, attributes) = (channel.into().resolved(self.pipeline), self.attributes()?);
        let topic = &channel;
        Ok(TopicOwner {
            pubsub: self
                .pubsub::<T, ()>(topic)?
                .create_with_attributes(&attributes)
                .map_err(|e| err("cannot create", topic)(&e))?,
            event: self
                .event(topic)?
                .create_with_attributes(&attributes)
                .map_err(|e| err("cannot create event", topic)(&e))?,
        })
    }

    fn open_slice<H, T>(&self, channel: impl Into<Channel>) -> Result<TopicOwner<S, [T], H>, BusError>
    where
        H: Debug + ZeroCopySend,
        T: Debug + ZeroCopySend + 'static,
    {
        let (channel, verifier) = (channel.into().resolved(self.pipeline), self.verifier()?);
        let topic = &channel;
        Ok(TopicOwner {
            pubsub: self
                .pubsub::<[T], H>(topic)?
                .open_with_attributes(&verifier)
                .map_err(|e| err("cannot open", topic)(&e))?,
            event: self
                .event(topic)?
                .open_with_attributes(&verifier)
                .map_err(|e| err("cannot open event", topic)(&e))?,
        })
    }

    fn open_plain<T: Debug + ZeroCopySend + 'static>(
        &self,
        channel: impl Into<Channel>,
    ) -> Result<TopicOwner<S, T, ()>, BusError> {
        let (channel, verifier) = (channel.into().resolved(self.pipeline), self.verifier()?);
        let topic = &channel;
        Ok(TopicOwner {
            pubsub: self
                .pubsub::<T, ()>(topic)?
                .open_with_attributes(&verifier)
                .map_err(|e| err("cannot open", topic)(&e))?,
            event: self
                .event(topic)?
                .open_with_attributes(&verifier)
                .map_err(|e| err("cannot open event", topic)(&e))?,
        })
    }

    /// A sender of slices of up to `max_len` elements.
    pub fn slice_outlet<H, T>(
        &self,
        channel: impl Into<Channel>,
        max_len: usize,
    ) -> Result<SliceOutlet<S, H, T>, BusError>
    where
        H: Debug + ZeroCopySend,
        T: Debug + ZeroCopySend + Copy + Default + 'static,
    {
        let channel = channel.into().resolved(self.pipeline);
        let owner = self.open_slice::<H, T>(channel)?;
        let topic = &channel;
        Ok(SliceOutlet {
            publisher: owner
                .pubsub
                .publisher_builder()
                .initial_max_slice_len(max_len)
                .create()
                .map_err(|e| err("publisher", topic)(&e))?,
            notifier: owner.event.notifier_builder().create().map_err(|e| err("notifier", topic)(&e))?,
            channel,
            _owner: owner,
        })
    }

    pub fn slice_inlet<H, T>(&self, channel: impl Into<Channel>) -> Result<SliceInlet<S, H, T>, BusError>
    where
        H: Debug + ZeroCopySend,
        T: Debug + ZeroCopySend + 'static,
    {
        let channel = channel.into().resolved(self.pipeline);
        let owner = self.open_slice::<H, T>(channel)?;
        let topic = &channel;
        Ok(SliceInlet {
            subscriber: owner.pubsub.subscriber_builder().create().map_err(|e| err("subscriber", topic)(&e))?,
            listener: owner.event.listener_builder().create().map_err(|e| err("listener", topic)(&e))?,
            channel,
            _owner: owner,
        })
    }

    pub fn outlet<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        channel: impl Into<Channel>,
    ) -> Result<Outlet<S, T>, BusError> {
        let channel = channel.into().resolved(self.pipeline);
        let owner = self.open_plain::<T>(channel)?;
        let topic = &channel;
        Ok(Outlet {
            publisher: owner.pubsub.publisher_builder().create().map_err(|e| err("publisher", topic)(&e))?,
            notifier: owner.event.notifier_builder().create().map_err(|e| err("notifier", topic)(&e))?,
            channel,
            _owner: owner,
        })
    }

    pub fn inlet<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        channel: impl Into<Channel>,
    ) -> Result<Inlet<S, T>, BusError> {
        let channel = channel.into().resolved(self.pipeline);
        let owner = self.open_plain::<T>(channel)?;
        let topic = &channel;
        Ok(Inlet {
            subscriber: owner.pubsub.subscriber_builder().create().map_err(|e| err("subscriber", topic)(&e))?,
            listener: owner.event.listener_builder().create().map_err(|e| err("listener", topic)(&e))?,
            channel,
            _owner: owner,
        })
    }

    /// A WaitSet of this bus's service type (termination signals end its waits).
    pub fn waitset(&self) -> Result<WaitSet<S>, BusError> {
        WaitSetBuilder::new().create::<S>().map_err(|e| BusError::Node(format!("waitset: {e:?}")))
    }
}

/// The services of a topic; whoever holds it keeps them alive.
pub struct TopicOwner<S: Service, P: Debug + IceoryxSend + ?Sized, H: Debug + ZeroCopySend> {
    pubsub: publish_subscribe::PortFactory<S, P, H>,
    event: event::PortFactory<S>,
}

/// Sends `header + [T]` samples, each followed by a notification.
pub struct SliceOutlet<S: Service, H: Debug + ZeroCopySend, T: Debug + ZeroCopySend + 'static> {
    publisher: Publisher<S, [T], H>,
    notifier: Notifier<S>,
    channel: Channel,
    _owner: TopicOwner<S, [T], H>,
}

impl<S: Service, H: Debug + ZeroCopySend + Default, T: Debug + ZeroCopySend + Copy + Default + 'static>
    SliceOutlet<S, H, T>
{
    /// Publishes `len` elements made by `fill` after `header`, zero-copy, and notifies; a sample
    /// that no subscriber received is an error (the next stage of the tick is gone).
    pub fn publish(&self, header: H, len: usize, fill: impl FnMut(usize) -> T) -> Result<(), BusError> {
        if self.offer(header, len, fill)? == 0 {
            return Err(BusError::Service {
                what: "send",
                topic: self.channel.to_string(),
                detail: "no subscriber received the sample".into(),
            });
        }
        Ok(())
    }

    /// [`SliceOutlet::publish`] for a topic whose readers may be gone without harm (weights
    /// while the run stops; the topic's history keeps the last sample): returns how many
    /// subscribers received it.
    pub fn offer(&self, header: H, len: usize, fill: impl FnMut(usize) -> T) -> Result<usize, BusError> {
        let mut sample = self.publisher.loan_slice_uninit(len).map_err(|e| err("loan", &self.channel)(&e))?;
        *sample.user_header_mut() = header;
        let sample = sample.write_from_fn(fill);
        let delivered = sample.send().map_err(|e| err("send", &self.channel)(&e))?;
        self.notifier.notify().map_err(|e| err("notify", &self.channel)(&e))?;
        Ok(delivered)
    }
}

/// Receives `header + [T]` samples; its listener is what a WaitSet waits on.
pub struct SliceInlet<S: Service, H: Debug + ZeroCopySend, T: Debug + ZeroCopySend + 'static> {
    subscriber: Subscriber<S, [T], H>,
    listener: Listener<S>,
    channel: Channel,
    _owner: TopicOwner<S, [T], H>,
}

impl<S: Service, H: Debug + ZeroCopySend, T: Debug + ZeroCopySend + 'static> SliceInlet<S, H, T> {
    pub fn listener(&self) -> &Listener<S> {
        &self.listener
    }

    /// Consumes pending notifications (the samples are what counts).
    pub fn drain_notifications(&self) -> Result<(), BusError> {
        self.listener.try_wait(|_| {}).map(|_| ()).map_err(|e| err("wait", &self.channel)(&e))
    }

    pub fn receive(&self) -> Result<Option<Sample<S, [T], H>>, BusError> {
        self.subscriber.receive().map_err(|e| err("receive", &self.channel)(&e))
    }
}

/// Sends single `T` samples, each followed by a notification.
pub struct Outlet<S: Service, T: Debug + ZeroCopySend + 'static> {
    publisher: Publisher<S, T, ()>,
    notifier: Notifier<S>,
    channel: Channel,
    _owner: TopicOwner<S, T, ()>,
}

impl<S: Service, T: Debug + ZeroCopySend + Copy + 'static> Outlet<S, T> {
    pub fn send(&self, value: T) -> Result<(), BusError> {
        self.publisher.send_copy(value).map_err(|e| err("send", &self.channel)(&e))?;
        self.notifier.notify().map_err(|e| err("notify", &self.channel)(&e))?;
        Ok(())
    }
}

/// Receives single `T` samples.
pub struct Inlet<S: Service, T: Debug + ZeroCopySend + 'static> {
    subscriber: Subscriber<S, T, ()>,
    listener: Listener<S>,
    channel: Channel,
    _owner: TopicOwner<S, T, ()>,
}

impl<S: Service, T: Debug + ZeroCopySend + Copy + 'static> Inlet<S, T> {
    pub fn listener(&self) -> &Listener<S> {
        &self.listener
    }

    pub fn drain_notifications(&self) -> Result<(), BusError> {
        self.listener.try_wait(|_| {}).map(|_| ()).map_err(|e| err("wait", &self.channel)(&e))
    }

    pub fn receive(&self) -> Result<Option<T>, BusError> {
        Ok(self.subscriber.receive().map_err(|e| err("receive", &self.channel)(&e))?.map(|s| *s.payload()))
    }
}

/// How long a stage waits for input before it reports itself idle.
pub const IDLE_REPORT: Duration = Duration::from_millis(250);

/// How soon a stage looks again after a notification that brought no new input. Across hosts
/// the link may deliver a notification before its sample (benches/benches/bridge.rs: about one
/// sample in a hundred); without the second look the sample would wait out [`IDLE_REPORT`].
pub const RECHECK: Duration = Duration::from_millis(2);

#[cfg(test)]
mod tests {
    use iceoryx2::prelude::*;

    use super::*;
    use crate::messages::{EPISODE, EpisodeEnd};

    /// An older version of a message type: same fields, the name of another protocol.
    #[repr(C)]
    #[derive(Debug, Default, ZeroCopySend)]
    #[type_name("boidspe.EpisodeEnd.v1")]
    struct EpisodeEndV1 {
        arena: u32,
    }

    /// Removes the domains of the given runs when dropped, after the nodes declared later.
    struct RemoveDomains(Vec<String>);

    impl Drop for RemoveDomains {
        fn drop(&mut self) {
            for run in &self.0 {
                remove_domain(&domain_prefix(run));
            }
        }
    }

    #[test]
    fn only_a_process_of_the_same_run_scenario_protocol_and_types_attaches() {
        let run = format!("bus-attach-{}", std::process::id());
        let other = format!("{run}-other");
        let _removed_at_the_end = RemoveDomains(vec![run.clone(), other.clone()]);
        let topology = Topology { agents: 1, pipelines: 1 };
        let owner = Bus::<ipc::Service>::join(&run, "owner", topology, 7).unwrap();
        let _topic = owner.create_topic::<EpisodeEnd>(&EPISODE).unwrap();
        let same = Bus::<ipc::Service>::join(&run, "same", topology, 7).unwrap();
        assert!(same.inlet::<EpisodeEnd>(&EPISODE).is_ok());
        let other_scenario = Bus::<ipc::Service>::join(&run, "other-scenario", topology, 8).unwrap();
        assert!(other_scenario.inlet::<EpisodeEnd>(&EPISODE).is_err(), "another scenario's hash");
        let other_run = Bus::<ipc::Service>::join(&other, "other-run", topology, 7).unwrap();
        assert!(other_run.inlet::<EpisodeEnd>(&EPISODE).is_err(), "another run's domain");

        let node = NodeBuilder::new().config(&domain_config(&run)).create::<ipc::Service>().unwrap();
        let name = ServiceName::new(&Channel::from(&EPISODE).to_string()).unwrap();
        let verifier = |protocol: &str| {
            AttributeVerifier::new()
                .require(&ATTR_PROTOCOL.try_into().unwrap(), &protocol.try_into().unwrap())
                .unwrap()
                .require(&ATTR_SCENARIO.try_into().unwrap(), &format!("{:016x}", 7).as_str().try_into().unwrap())
                .unwrap()
        };
        let open_as = |protocol: &str| {
            node.service_builder(&name).publish_subscribe::<EpisodeEnd>().open_with_attributes(&verifier(protocol))
        };
        assert!(open_as(&PROTOCOL_VERSION.to_string()).is_ok(), "the same protocol, by hand");
        assert!(open_as(&(PROTOCOL_VERSION - 1).to_string()).is_err(), "another protocol version");
        let old_type = node
            .service_builder(&name)
            .publish_subscribe::<EpisodeEndV1>()
            .open_with_attributes(&verifier(&PROTOCOL_VERSION.to_string()));
        assert!(old_type.is_err(), "a message type of another version");
    }
}
