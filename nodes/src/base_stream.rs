//! The drone's rate on the wire, both ways: one `sensor_msgs/Imu` per sample on
//! `disturbance/imu` (replay, relay, real-time synthesis), or a control period of them per
//! `eots_msgs/ImuBatch` on `disturbance/imu_batch` (synthesis in lockstep). The source sends
//! one or the other ([`BaseStreamOut`]); a reader of the disturbance subscribes both
//! ([`BaseStream`]) and sees samples either way, one at a time in stamp order (a run has one
//! source, so the two never interleave).

use eots_msgs::eots_msgs::ImuBatch;
use eots_msgs::sensor_msgs::Imu;
use ros2_client::{Publisher, QosProfile, Subscription};

use crate::contract::topics;
use crate::runtime::{NodeError, RosNode};
use crate::wait::Waiter;

/// Both disturbance topics, read as one stream of samples.
pub struct BaseStream {
    single: Subscription<Imu>,
    batch: Subscription<ImuBatch>,
}

impl BaseStream {
    /// Subscribes both topics with `qos`.
    pub fn subscribe(node: &mut RosNode, qos: QosProfile) -> Result<Self, NodeError> {
        Ok(BaseStream {
            single: node.subscription::<Imu>(topics::BASE_IMU, Imu::TYPE_NAME, qos.clone())?,
            batch: node.subscription::<ImuBatch>(
                topics::BASE_IMU_BATCH,
                ImuBatch::TYPE_NAME,
                qos,
            )?,
        })
    }

    /// Wake `waiter` when either topic has data.
    pub fn watch(&mut self, waiter: &mut Waiter) -> Result<(), NodeError> {
        waiter.watch(&mut self.single)?;
        waiter.watch(&mut self.batch)
    }

    /// Hands every sample that has arrived to `each`, in order.
    pub fn for_each(&self, mut each: impl FnMut(Imu)) {
        let _ = self.drain(|imu| {
            each(imu);
            Ok::<(), std::convert::Infallible>(())
        });
    }

    /// Hands every sample that has arrived to `each`, in order; stops at its first error.
    pub fn drain<E>(&self, mut each: impl FnMut(Imu) -> Result<(), E>) -> Result<(), E> {
        while let Ok(Some((imu, _))) = self.single.take() {
            each(imu)?;
        }
        while let Ok(Some((batch, _))) = self.batch.take() {
            // A batch whose arrays disagree in length is no stream: its samples are dropped
            // (the reader then sees the gap), as a message that does not decode would be.
            for imu in batch.samples().into_iter().flatten() {
                each(imu)?;
            }
        }
        Ok(())
    }
}

/// The source's side: each sample its own `Imu`, or gathered into `ImuBatch`es of `size`.
pub enum BaseStreamOut {
    Single(Publisher<Imu>),
    Batched {
        publisher: Publisher<ImuBatch>,
        size: usize,
        pending: ImuBatch,
    },
}

impl BaseStreamOut {
    /// The publisher of `size` samples per `ImuBatch` (`0`: one `Imu` per sample), with the
    /// suite's QoS for the node's time base.
    pub fn advertise(node: &mut RosNode, size: usize) -> Result<Self, NodeError> {
        let on_sim_time = node.use_sim_time();
        if size == 0 {
            let qos = topics::offered_qos(topics::BASE_IMU, on_sim_time);
            return Ok(BaseStreamOut::Single(
                node.publisher::<Imu>(topics::BASE_IMU, qos)?,
            ));
        }
        let qos = topics::offered_qos(topics::BASE_IMU_BATCH, on_sim_time);
        Ok(BaseStreamOut::Batched {
            publisher: node.publisher::<ImuBatch>(topics::BASE_IMU_BATCH, qos)?,
            size,
            pending: ImuBatch::default(),
        })
    }

    pub fn samples_per_message(&self) -> usize {
        match self {
            BaseStreamOut::Single(_) => 1,
            BaseStreamOut::Batched { size, .. } => *size,
        }
    }

    /// A batch is begun and not yet sent.
    pub fn holds_samples(&self) -> bool {
        matches!(self, BaseStreamOut::Batched { pending, .. } if !pending.is_empty())
    }

    /// The topic it publishes (relative, as [`topics`] names it).
    pub fn topic(&self) -> &'static str {
        match self {
            BaseStreamOut::Single(_) => topics::BASE_IMU,
            BaseStreamOut::Batched { .. } => topics::BASE_IMU_BATCH,
        }
    }

    /// Sends `imu`, or holds it until its batch is full.
    pub fn push(&mut self, imu: Imu) -> Result<(), String> {
        match self {
            BaseStreamOut::Single(p) => p.publish(imu).map_err(|e| format!("{e:?}")),
            BaseStreamOut::Batched { size, pending, .. } => {
                if !pending.push(&imu) {
                    // Another frame, or the attitude now given or no longer: a batch of its own.
                    self.flush()?;
                    return self.push(imu);
                }
                if pending.len() < *size {
                    return Ok(());
                }
                self.flush()
            }
        }
    }

    /// Sends what a batch holds so far (the end of the stream).
    pub fn flush(&mut self) -> Result<(), String> {
        match self {
            BaseStreamOut::Batched {
                publisher, pending, ..
            } if !pending.is_empty() => publisher
                .publish(std::mem::take(pending))
                .map_err(|e| format!("{e:?}")),
            _ => Ok(()),
        }
    }

    /// [`RosNode::wait_for_subscriber`] of the publisher.
    pub fn wait_for_subscriber(&self, node: &RosNode, timeout: std::time::Duration) -> bool {
        match self {
            BaseStreamOut::Single(p) => node.wait_for_subscriber(p, timeout),
            BaseStreamOut::Batched { publisher, .. } => {
                node.wait_for_subscriber(publisher, timeout)
            }
        }
    }
}
