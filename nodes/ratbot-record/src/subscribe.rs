//! A recorded topic: its channel in the bag, a raw DDS reader with QoS matching what the
//! writers offer, and a task that forwards every sample with its times and sequence.

use anyhow::{Context, Result, bail};
use ratbot_bag::{BagWriter, ChannelId, TopicSpec};
use ratbot_node::ros2_client::QosProfile;
use ratbot_node::ros2_client::qos::{Durability, History, Reliability, WhenFull};
use rustdds::{QosPolicies, TopicKind};
use tokio::sync::mpsc;

use crate::discovery::{SeenTopic, request_for};
use crate::raw::{RawAdapter, RawSample, timestamp_ns};
use crate::sink::Sample;

/// Adds the topic to the bag and starts a task that forwards its raw samples.
#[allow(clippy::too_many_arguments)]
pub fn subscribe(
    dp: &rustdds::DomainParticipant,
    subscriber: &rustdds::Subscriber,
    writer: &mut BagWriter,
    topic: &str,
    seen: &SeenTopic,
    depth: usize,
    tx: mpsc::Sender<Sample>,
    index: usize,
) -> Result<(ChannelId, tokio::task::JoinHandle<()>)> {
    let Some(ros_type) = &seen.ros_type else {
        bail!("`{}` is not a ROS 2 message type", seen.dds_type);
    };
    let request = request_for(&seen.offers);
    let qos = reader_qos(request, depth);
    let dds_topic = dp
        .create_topic(
            seen.dds_topic.clone(),
            seen.dds_type.clone(),
            &qos,
            TopicKind::NoKey,
        )
        .context("DDS topic")?;
    let reader = subscriber
        .create_simple_datareader_no_key::<RawSample, RawAdapter>(&dds_topic, Some(qos))
        .context("DDS reader")?;
    // The channel only once the reader exists: a refused reader (DDS Security's
    // permissions) must leave no channel without messages, nor shift the channel ids
    // against the per-topic counts.
    let ch = writer.add_topic(TopicSpec {
        topic: topic.to_string(),
        type_name: ros_type.clone(),
        qos: seen.offers.clone(),
    })?;
    debug_assert_eq!(ch, index);
    let task = tokio::spawn(async move {
        use futures::StreamExt;
        let stream = reader.as_async_stream();
        futures::pin_mut!(stream);
        while let Some(r) = stream.next().await {
            let Ok(dcc) = r else { continue };
            let log_time = timestamp_ns(dcc.receive_instant);
            let publish_time = dcc.source_timestamp().map(timestamp_ns).unwrap_or(log_time);
            let sample = Sample {
                channel: ch,
                log_time,
                publish_time,
                writer: dcc.writer_guid,
                sequence: dcc.sequence_number.into(),
                bytes: dcc.into_value().0,
            };
            if tx.send(sample).await.is_err() {
                break;
            }
        }
    });
    Ok((ch, task))
}

pub fn reader_qos(req: ratbot_bag::RecordedQos, depth: usize) -> QosPolicies {
    let p = QosProfile::subscription_default()
        .reliability(if req.reliable {
            Reliability::Reliable {
                when_full: WhenFull::DEFAULT,
            }
        } else {
            Reliability::BestEffort
        })
        .durability(if req.transient_local {
            Durability::TransientLocal
        } else {
            Durability::Volatile
        })
        .history(History::KeepLast { depth });
    (&p).into()
}
