//! Typed publishers and subscriptions; a subscription survives undecodable samples and
//! refuses samples over its size limit before decoding them.

use std::{
    sync::{
        Arc, Mutex,
        atomic::{AtomicU64, Ordering},
    },
    time::{Duration, Instant},
};

use std::marker::PhantomData;

use futures::{Stream, StreamExt};
use ros2_client::{MessageInfo, Publisher};
use rustdds::{CDRDeserializerAdapter, RepresentationIdentifier, no_key};
use serde::{Serialize, de::DeserializeOwned};

use crate::error::{NodeError, Result};

/// Minimum interval between two "undecodable sample" warnings of one subscription.
pub const BAD_SAMPLE_WARN_INTERVAL: Duration = Duration::from_secs(1);

/// Runs `f` and sends what its publishes wrote as one datagram per reader address, at
/// its end, instead of one per sample and reader when each is published.
///
/// For a loop that publishes several topics each cycle to the same readers (the gait's
/// `/gait/state` and `/joint_commands` both go to the recorder and to Foxglove): each
/// reader process takes one datagram and one wake-up a cycle, and the publisher makes
/// one `sendto` per reader address instead of one per topic. Only
/// samples rustdds sends from the publishing thread are held back (not fragmented ones,
/// nor secured writers' samples). A coalesced datagram that meets a full socket is lost
/// as a datagram lost on the network: reliable readers get it again through the
/// protocol's repair, best-effort ones do not. A topic that publishes twice in one call
/// should stay small: a fragmented second sample leaves at once and can overtake the
/// first. Nested calls join the outer one.
pub fn coalesce<R>(f: impl FnOnce() -> R) -> R {
    rustdds::coalesce_sends(f)
}

/// A publisher that can wait until its reliable readers have acknowledged what it wrote,
/// for a one-shot command from a short-lived tool (`ratbot-ctl gait`): exiting right
/// after the write loses a sample that still needs a repair (a lossy link, or a secured
/// reader whose keys arrived after the write). ros2-client's `Publisher` does not expose
/// rustdds's acknowledgement wait, so this is a rustdds writer on the node's participant
/// (it is missing from the node's `ros_discovery_info` graph entry, nothing else).
pub struct AckedPublisher<M: Serialize> {
    writer: no_key::DataWriter<M, rustdds::CDRSerializerAdapter<M>>,
    topic: String,
    /// Matched readers, from the writer's PublicationMatched events (atomic so that a
    /// node's main future holding it stays `Send`, as [`crate::run`] needs).
    matched: std::sync::atomic::AtomicI32,
}

impl<M: Serialize> AckedPublisher<M> {
    pub(crate) fn new(
        writer: no_key::DataWriter<M, rustdds::CDRSerializerAdapter<M>>,
        topic: String,
    ) -> Self {
        Self {
            writer,
            topic,
            matched: std::sync::atomic::AtomicI32::new(0),
        }
    }
    /// Publishes one message.
    pub fn publish(&self, msg: M) -> Result<()> {
        self.writer
            .write(msg, None)
            .map_err(|e| NodeError::Publish {
                topic: self.topic.clone(),
                reason: e.to_string(),
            })
    }
    /// How many readers have matched (rustdds's `get_matched_subscriptions` is a
    /// placeholder that panics: this counts its status events).
    pub fn matched(&self) -> usize {
        use rustdds::{StatusEvented, dds::statusevents::DataWriterStatus};
        while let Some(status) = self.writer.try_recv_status() {
            if let DataWriterStatus::PublicationMatched { current, .. } = status {
                self.matched
                    .store(current.count(), std::sync::atomic::Ordering::Relaxed);
            }
        }
        self.matched
            .load(std::sync::atomic::Ordering::Relaxed)
            .max(0) as usize
    }
    /// Waits until `n` readers have matched, or `timeout`; whether they did.
    pub async fn wait_for_matched(&self, n: usize, timeout: Duration) -> bool {
        let deadline = tokio::time::Instant::now() + timeout;
        while self.matched() < n {
            if tokio::time::Instant::now() >= deadline {
                return false;
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        true
    }
    /// Waits until every matched reader has acknowledged everything written, or
    /// `timeout`; whether they did.
    pub async fn wait_acknowledged(&self, timeout: Duration) -> bool {
        matches!(
            tokio::time::timeout(timeout, self.writer.async_wait_for_acknowledgments()).await,
            Ok(Ok(true))
        )
    }
    /// The ROS topic name.
    pub fn topic(&self) -> &str {
        &self.topic
    }
}

/// A typed publisher on one ROS topic.
pub struct TypedPublisher<M: Serialize> {
    inner: Publisher<M>,
    topic: String,
}

impl<M: Serialize> TypedPublisher<M> {
    pub(crate) fn new(inner: Publisher<M>, topic: String) -> Self {
        Self { inner, topic }
    }
    /// Publishes one message (non-blocking under the crate's QoS presets).
    pub fn publish(&self, msg: M) -> Result<()> {
        self.inner.publish(msg).map_err(|e| NodeError::Publish {
            topic: self.topic.clone(),
            reason: e.to_string(),
        })
    }
    /// Publishes, logging a failure as a WARN instead of returning it: for loops that go
    /// on whatever one sample's fate.
    pub fn publish_or_warn(&self, msg: M) {
        if let Err(e) = self.publish(msg) {
            tracing::warn!("{e}");
        }
    }
    /// The ROS topic name.
    pub fn topic(&self) -> &str {
        &self.topic
    }
    /// The underlying ros2-client publisher.
    pub fn raw(&self) -> &Publisher<M> {
        &self.inner
    }
    /// Waits until at least `n` subscriptions have matched, or `timeout` passes; returns
    /// whether they did.
    ///
    /// Polls the match count instead of using `Publisher::wait_for_subscription`:
    /// ros2-client 0.12 re-checks the count only on a status event, which it drops when its
    /// 8-slot event channel is full, so that wait can miss the match and never end (see
    /// `nodes/lib/ratbot-node/README.md`).
    pub async fn wait_for_subscribers(
        &self,
        node: &ros2_client::Node,
        n: usize,
        timeout: Duration,
    ) -> bool {
        let deadline = tokio::time::Instant::now() + timeout;
        loop {
            // ros2-client logs an error when asked about a writer that has matched
            // nothing yet, so ask only once discovery has seen enough subscriptions.
            if self.discovered_subscribers(node) >= n
                && self.inner.get_subscription_count(node) >= n
            {
                return true;
            }
            if tokio::time::Instant::now() >= deadline {
                return false;
            }
            tokio::time::sleep(MATCH_POLL_INTERVAL).await;
        }
    }
}

impl<M: Serialize> TypedPublisher<M> {
    /// How many subscriptions of this topic discovery has seen (matched or not; 0 for a
    /// relative topic name).
    pub fn discovered_subscribers(&self, node: &ros2_client::Node) -> usize {
        if self.topic.starts_with('/') {
            node.subscription_count(&self.topic)
        } else {
            0
        }
    }
}

/// How often [`TypedPublisher::wait_for_subscribers`] looks at the match count.
const MATCH_POLL_INTERVAL: Duration = Duration::from_millis(20);

/// Largest sample (serialized CDR bytes after the 4-byte encapsulation header) a
/// subscription takes unless it is given its own limit
/// ([`crate::RatNode::subscription_limited`]). A larger one is counted and dropped
/// without being decoded.
pub const DEFAULT_MAX_SAMPLE_BYTES: usize = 64 * 1024;

#[derive(Debug, Default)]
struct BadSamples {
    count: AtomicU64,
    oversized: AtomicU64,
    largest_refused: AtomicU64,
    last_warn: Mutex<Option<(Instant, u64)>>,
}

/// Why a sample was not delivered.
#[derive(Debug, thiserror::Error)]
pub enum SampleError {
    /// Over the subscription's size limit; the bytes were not decoded.
    #[error("sample of {len} bytes is over this topic's limit of {limit} bytes (not decoded)")]
    TooLarge {
        /// Serialized size.
        len: usize,
        /// The subscription's limit.
        limit: usize,
    },
    /// The bytes are not a valid CDR encoding of the type.
    #[error("{0}")]
    Cdr(String),
}

/// rustdds adapter of a [`TypedSubscription`]: CDR like ros2-client's, through
/// [`LimitedDecoder`].
pub struct LimitedAdapter<M>(PhantomData<fn() -> M>);

impl<M: DeserializeOwned> no_key::DeserializerAdapter<M> for LimitedAdapter<M> {
    type Error = SampleError;
    type Decoded = M;
    fn supported_encodings() -> &'static [RepresentationIdentifier] {
        <CDRDeserializerAdapter<M> as no_key::DeserializerAdapter<M>>::supported_encodings()
    }
    fn transform_decoded(decoded: M) -> M {
        decoded
    }
}

/// Checks a sample's size before handing it to the CDR decoder.
pub struct LimitedDecoder<M> {
    limit: usize,
    bad: Arc<BadSamples>,
    _m: PhantomData<fn() -> M>,
}

impl<M> Clone for LimitedDecoder<M> {
    fn clone(&self) -> Self {
        Self {
            limit: self.limit,
            bad: Arc::clone(&self.bad),
            _m: PhantomData,
        }
    }
}

impl<'de, M: DeserializeOwned> no_key::Decode<'de, M> for LimitedDecoder<M> {
    type Error = SampleError;
    fn decode_bytes(
        self,
        input: &'de [u8],
        encoding: RepresentationIdentifier,
    ) -> std::result::Result<M, SampleError> {
        if input.len() > self.limit {
            self.bad.oversized.fetch_add(1, Ordering::Relaxed);
            self.bad
                .largest_refused
                .fetch_max(input.len() as u64, Ordering::Relaxed);
            return Err(SampleError::TooLarge {
                len: input.len(),
                limit: self.limit,
            });
        }
        <CDRDeserializerAdapter<M> as no_key::DefaultDecoder<M>>::DECODER
            .decode_bytes(input, encoding)
            .map_err(|e| SampleError::Cdr(e.to_string()))
    }
}

/// The rustdds reader behind a [`TypedSubscription`].
pub type RawReader<M> = no_key::SimpleDataReader<M, LimitedAdapter<M>>;

/// A typed subscription whose stream never ends and skips (logs, counts) undecodable
/// samples and samples over its size limit; the latter are refused before decoding.
///
/// It is a rustdds reader on the node's participant rather than a ros2-client
/// `Subscription`, because ros2-client 0.12 has no way to put a size check in front of
/// its decoder (see `nodes/lib/ratbot-node/README.md`).
pub struct TypedSubscription<M: DeserializeOwned + 'static> {
    inner: RawReader<M>,
    topic: String,
    limit: usize,
    bad: Arc<BadSamples>,
}

impl<M: DeserializeOwned + 'static> TypedSubscription<M> {
    pub(crate) fn new(inner: RawReader<M>, topic: String, limit: usize) -> Self {
        Self {
            inner,
            topic,
            limit,
            bad: Arc::default(),
        }
    }

    fn decoder(&self) -> LimitedDecoder<M> {
        LimitedDecoder {
            limit: self.limit,
            bad: Arc::clone(&self.bad),
            _m: PhantomData,
        }
    }

    /// Waits for the next good message with its metadata.
    pub async fn recv(&self) -> (M, MessageInfo) {
        let s = self.stream();
        futures::pin_mut!(s);
        loop {
            if let Some(item) = s.next().await {
                return item;
            }
            // The rustdds stream is documented never to end; if it did, do not spin.
            tracing::error!(topic = %self.topic, "subscription stream ended unexpectedly");
            std::future::pending::<()>().await;
        }
    }

    /// `first` and whatever good messages are queued behind it, `max` in all at most:
    /// under a flood each costs a check, not a trip round the node's loop.
    pub fn batch(&self, first: M, max: usize) -> Vec<M> {
        let mut v = vec![first];
        while v.len() < max {
            match self.try_recv() {
                Some((m, _)) => v.push(m),
                None => break,
            }
        }
        v
    }

    /// Takes one good message if one is waiting, without blocking.
    pub fn try_recv(&self) -> Option<(M, MessageInfo)> {
        self.inner.drain_read_notifications();
        loop {
            match self.inner.try_take_one_with(self.decoder()) {
                Ok(Some(dcc)) => return Some(to_message(dcc)),
                Ok(None) => return None,
                Err(e) => self.note_error(&e),
            }
        }
    }

    /// Endless stream of good messages; errors are logged (rate-limited), counted and skipped.
    pub fn stream(&self) -> impl Stream<Item = (M, MessageInfo)> + '_ {
        self.inner
            .as_async_stream_with(self.decoder())
            .filter_map(move |r| {
                let out = match r {
                    Ok(dcc) => Some(to_message(dcc)),
                    Err(e) => {
                        self.note_error(&e);
                        None
                    }
                };
                std::future::ready(out)
            })
    }

    /// Samples dropped so far because they did not deserialize, were over the size limit,
    /// or another read error.
    pub fn bad_samples(&self) -> u64 {
        self.bad.count.load(Ordering::Relaxed)
    }

    /// Of [`Self::bad_samples`], those refused for their size (not decoded).
    pub fn oversized_samples(&self) -> u64 {
        self.bad.oversized.load(Ordering::Relaxed)
    }

    /// Size in bytes of the largest sample refused for its size (0: none).
    pub fn largest_refused(&self) -> u64 {
        self.bad.largest_refused.load(Ordering::Relaxed)
    }

    /// The size limit, bytes of serialized CDR.
    pub fn max_sample_bytes(&self) -> usize {
        self.limit
    }

    /// The ROS topic name.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// The underlying rustdds reader.
    pub fn raw(&self) -> &RawReader<M> {
        &self.inner
    }

    fn note_error(&self, e: &rustdds::dds::ReadError) {
        let n = self.bad.count.fetch_add(1, Ordering::Relaxed) + 1;
        let Ok(mut last) = self.bad.last_warn.lock() else {
            return;
        };
        let now = Instant::now();
        let due = match *last {
            None => true,
            Some((t, _)) => now.duration_since(t) >= BAD_SAMPLE_WARN_INTERVAL,
        };
        if due {
            let since = n - last.map(|(_, c)| c).unwrap_or(0);
            let reason = crate::bounded::truncate(&e.to_string(), crate::bounded::MAX_REASON_BYTES);
            tracing::warn!(
                topic = %self.topic,
                dropped_total = n,
                dropped_since_last_warning = since,
                "dropping sample: {reason}"
            );
            *last = Some((now, n));
        }
    }
}

fn to_message<M>(dcc: no_key::DeserializedCacheChange<M>) -> (M, MessageInfo) {
    let info = MessageInfo::from(&dcc);
    (dcc.into_value(), info)
}
