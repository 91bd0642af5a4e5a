//! [`RatNode`]: a ROS 2 node with parameters, rosout and typed pub/sub, built by [`NodeBuilder`].

use ros2_client::{
    Context, MessageTypeName, Node, NodeName, NodeOptions, ParameterValue, QosProfile,
    rosout::RosoutRaw,
};
use serde::{Serialize, de::DeserializeOwned};

use ratbot_msgs::RosMessage;

use crate::{
    context::DdsConfig,
    diagnostics::Diagnostics,
    error::{NodeError, Result},
    names::{NodeArgs, remap_topic, topic_name},
    params::{ParamDecl, Params},
    pubsub::{
        AckedPublisher, DEFAULT_MAX_SAMPLE_BYTES, LimitedAdapter, TypedPublisher, TypedSubscription,
    },
    realtime, rosout,
};

/// Builder for a [`RatNode`].
pub struct NodeBuilder {
    default_name: String,
    args: NodeArgs,
    dds: Option<DdsConfig>,
    params: Vec<ParamDecl>,
    rosout: bool,
}

impl NodeBuilder {
    /// A node called `default_name` in `/` unless flags say otherwise.
    pub fn new(default_name: &str) -> Self {
        Self {
            default_name: default_name.to_string(),
            args: NodeArgs::default(),
            dds: None,
            params: Vec::new(),
            rosout: true,
        }
    }
    /// Takes name, namespace, domain id and interfaces from the shared flags.
    pub fn args(mut self, args: &NodeArgs) -> Self {
        self.args = args.clone();
        self
    }
    /// Overrides the namespace.
    pub fn namespace(mut self, ns: &str) -> Self {
        self.args.namespace = Some(ns.to_string());
        self
    }
    /// Uses this DDS config instead of flags/environment (tests pass an explicit domain id).
    pub fn dds(mut self, cfg: DdsConfig) -> Self {
        self.dds = Some(cfg);
        self
    }
    /// Declares a parameter.
    pub fn param(mut self, decl: ParamDecl) -> Self {
        self.params.push(decl);
        self
    }
    /// Whether to publish `/rosout` and mirror `tracing` events there (default true).
    pub fn rosout(mut self, on: bool) -> Self {
        self.rosout = on;
        self
    }

    /// Opens the participant, creates the node and starts its spinner (parameter services,
    /// discovery) as a tokio task. Must be called inside a tokio runtime.
    pub fn build(self) -> Result<RatNode> {
        let mut dds = match self.dds {
            Some(d) => d,
            None => self.args.dds_config()?,
        };
        let name = self.args.node_name(&self.default_name)?;
        if dds.enclave.is_none() {
            dds.enclave = self.args.enclave_dir(&name.fully_qualified_name())?;
        }
        let params = Params::new(self.params)?;
        // Before the participant starts rustdds's threads, so they inherit the policy; then
        // once more for any thread that did not.
        let rt = self
            .args
            .rt_priority()?
            .filter(|&p| realtime::apply_or_warn(p, &self.default_name));
        let context = dds.create_context()?;
        if let Some(p) = rt
            && let Err(e) = realtime::apply(p)
        {
            tracing::warn!("SCHED_FIFO for the DDS threads: {e}");
        }
        let mut node = RatNode::create(context, name, params, self.rosout)?;
        node.remaps = self.args.remaps.clone();
        Ok(node)
    }
}

/// A running ROS 2 node.
pub struct RatNode {
    // Field order matters: the node must drop (and stop its spinner) before the context.
    // `None` only inside `close`, which consumes the RatNode.
    node: Option<Node>,
    // The DDS subscriber of the node's (size-limited) subscriptions.
    subscriber: Option<rustdds::Subscriber>,
    context: Context,
    params: Params,
    fqn: String,
    spinner: Option<tokio::task::JoinHandle<()>>,
    remaps: Vec<(String, String)>,
}

impl RatNode {
    fn create(context: Context, name: NodeName, params: Params, rosout_on: bool) -> Result<Self> {
        let opts = params.install(
            NodeOptions::new()
                .enable_rosout(rosout_on)
                .start_parameter_services(true),
        );
        let mut node = context
            .new_node(name, opts)
            .map_err(|e| NodeError::NodeCreate(e.to_string()))?;
        params.start();
        let fqn = node.fully_qualified_name();
        let spinner = node.spinner()?;
        let task_name = fqn.clone();
        let spinner = tokio::spawn(async move {
            if let Err(e) = spinner.spin().await {
                tracing::error!(node = %task_name, "node spinner failed: {e}");
            }
        });
        if rosout_on {
            rosout::attach(node.rosout_writer(), &fqn);
        }
        tracing::debug!(node = %fqn, domain = context.domain_id(), "node started");
        Ok(Self {
            node: Some(node),
            subscriber: None,
            context,
            params,
            fqn,
            spinner: Some(spinner),
            remaps: Vec::new(),
        })
    }

    /// Creates a publisher with an explicit ROS type name (`pkg`, `Type`).
    pub fn publisher_typed<M: Serialize>(
        &mut self,
        topic: &str,
        type_name: MessageTypeName,
        qos: QosProfile,
    ) -> Result<TypedPublisher<M>> {
        let topic = self.remapped(topic);
        let t = self
            .node_mut()
            .create_topic(&topic_name(&topic)?, type_name, &qos)?;
        let p = self.node_mut().create_publisher::<M>(&t, Some(qos))?;
        Ok(TypedPublisher::new(p, topic))
    }

    /// Creates a subscription with an explicit ROS type name (`pkg`, `Type`), taking
    /// samples up to [`DEFAULT_MAX_SAMPLE_BYTES`].
    pub fn subscription_typed<M: DeserializeOwned + 'static>(
        &mut self,
        topic: &str,
        type_name: MessageTypeName,
        qos: QosProfile,
    ) -> Result<TypedSubscription<M>> {
        self.subscription_typed_limited(topic, type_name, qos, DEFAULT_MAX_SAMPLE_BYTES)
    }

    /// Like [`Self::subscription_typed`], refusing (before decoding) every sample whose
    /// serialized CDR is over `max_sample_bytes`.
    pub fn subscription_typed_limited<M: DeserializeOwned + 'static>(
        &mut self,
        topic: &str,
        type_name: MessageTypeName,
        qos: QosProfile,
        max_sample_bytes: usize,
    ) -> Result<TypedSubscription<M>> {
        let topic = self.remapped(topic);
        let t = self
            .node_mut()
            .create_topic(&topic_name(&topic)?, type_name, &qos)?;
        if self.subscriber.is_none() {
            let sub = self
                .context
                .domain_participant()
                .create_subscriber(&rustdds::QosPolicies::builder().build())
                .map_err(ros2_client::CreateError::from)?;
            self.subscriber = Some(sub);
        }
        let Some(subscriber) = &self.subscriber else {
            unreachable!("created above")
        };
        let reader = subscriber
            .create_simple_datareader_no_key::<M, LimitedAdapter<M>>(
                &t,
                Some(rustdds::QosPolicies::from(&qos)),
            )
            .map_err(ros2_client::CreateError::from)?;
        Ok(TypedSubscription::new(reader, topic, max_sample_bytes))
    }

    /// Creates a publisher for a `ratbot-msgs` type.
    pub fn publisher<M: RosMessage>(
        &mut self,
        topic: &str,
        qos: QosProfile,
    ) -> Result<TypedPublisher<M>> {
        self.publisher_typed(topic, M::message_type_name(), qos)
    }

    /// Creates a publisher that can wait for its readers' acknowledgements
    /// ([`AckedPublisher`]), for a `ratbot-msgs` type.
    pub fn acked_publisher<M: RosMessage>(
        &mut self,
        topic: &str,
        qos: QosProfile,
    ) -> Result<AckedPublisher<M>> {
        let topic = self.remapped(topic);
        let ns = self.node_ref().namespace().to_string();
        let node_name = NodeName::new(&ns, "node").map_err(|e| NodeError::BadName {
            name: ns.clone(),
            reason: e.to_string(),
        })?;
        let dds_name = topic_name(&topic)?.to_dds_name("rt", &node_name, "");
        let dp = self.context().domain_participant();
        // Keep all: a KeepLast writer does not wait for a reader that has acknowledged
        // nothing yet (rustdds patch 6, third_party/PATCHES.md), so its acknowledgement
        // wait would end before the first ACKNACK.
        let qos = qos.history(ros2_client::qos::History::KeepAll);
        let qos: rustdds::QosPolicies = (&qos).into();
        let dds = |e: rustdds::dds::CreateError| NodeError::Publish {
            topic: topic.clone(),
            reason: e.to_string(),
        };
        let t = dp
            .create_topic(
                dds_name,
                M::message_type_name().dds_msg_type(),
                &qos,
                rustdds::TopicKind::NoKey,
            )
            .map_err(dds)?;
        let writer = dp
            .create_publisher(&qos)
            .map_err(dds)?
            .create_datawriter_no_key::<M, rustdds::CDRSerializerAdapter<M>>(&t, Some(qos))
            .map_err(dds)?;
        Ok(AckedPublisher::new(writer, topic))
    }

    /// Creates a subscription for a `ratbot-msgs` type.
    pub fn subscription<M: RosMessage + 'static>(
        &mut self,
        topic: &str,
        qos: QosProfile,
    ) -> Result<TypedSubscription<M>> {
        self.subscription_typed(topic, M::message_type_name(), qos)
    }

    /// Creates a subscription for a `ratbot-msgs` type that refuses samples over
    /// `max_sample_bytes` of serialized CDR before decoding them.
    pub fn subscription_limited<M: RosMessage + 'static>(
        &mut self,
        topic: &str,
        qos: QosProfile,
        max_sample_bytes: usize,
    ) -> Result<TypedSubscription<M>> {
        self.subscription_typed_limited(topic, M::message_type_name(), qos, max_sample_bytes)
    }

    /// A `/diagnostics` publisher naming statuses `"<node base name>: <thing>"`.
    pub fn diagnostics(&mut self) -> Result<Diagnostics> {
        let p = self.publisher(crate::diagnostics::TOPIC, crate::qos::diagnostics())?;
        let name = self.node_ref().base_name().to_string();
        Ok(Diagnostics::new(p, &name))
    }

    /// The declared parameters (typed reads, change notifications).
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Sets a parameter locally, with the same validation and notification as a remote set.
    ///
    /// A value equal to the current one changes nothing: no set, no `/parameter_events`,
    /// no change notification (a command repeated at 1 kHz costs no more than a compare).
    pub fn set_param(&self, name: &str, value: ParameterValue) -> std::result::Result<(), String> {
        if self.params.get(name).as_ref() == Some(&value) {
            return Ok(());
        }
        self.node_ref().set_parameter(name, value)
    }

    /// Fully qualified node name, e.g. `/ratbot/gait`.
    pub fn fully_qualified_name(&self) -> &str {
        &self.fqn
    }

    /// Base node name, e.g. `gait`.
    pub fn base_name(&self) -> &str {
        self.node_ref().base_name()
    }

    /// DDS domain id in use.
    pub fn domain_id(&self) -> u16 {
        self.context.domain_id()
    }

    /// The ros2-client node (escape hatch).
    pub fn ros_node(&mut self) -> &mut Node {
        self.node_mut()
    }

    /// The ros2-client context (escape hatch).
    pub fn context(&self) -> &Context {
        &self.context
    }

    /// Stops rosout forwarding and the spinner and waits up to 1 s for the spinner task to
    /// end, so its DDS readers go while the participant still runs.
    ///
    /// Prefer this at the end of `main` over a plain drop (which leaves the spinner task to
    /// die with the runtime, after the participant, and makes rustdds log teardown errors).
    pub async fn close(mut self) {
        rosout::detach(&self.fqn);
        // Dropping the node signals the spinner (signalling it before as well makes
        // ros2-client log "Cannot notify spin task to stop").
        drop(self.node.take());
        if let Some(h) = self.spinner.take() {
            let _ = tokio::time::timeout(std::time::Duration::from_secs(1), h).await;
        }
    }
}

impl RatNode {
    /// `topic` after the `--ros-args -r` remaps; logged when a rule applies.
    fn remapped(&self, topic: &str) -> String {
        let ns = self.node_ref().namespace().to_string();
        let to = remap_topic(&ns, topic, &self.remaps);
        if to != topic {
            tracing::info!("topic {topic} remapped to {to}");
        }
        to
    }
    fn node_ref(&self) -> &Node {
        self.node.as_ref().expect("the node is present until close")
    }
    fn node_mut(&mut self) -> &mut Node {
        self.node.as_mut().expect("the node is present until close")
    }
}

impl Drop for RatNode {
    fn drop(&mut self) {
        // ros2-client's Node::drop signals the spinner; signalling twice logs errors.
        rosout::detach(&self.fqn);
    }
}
