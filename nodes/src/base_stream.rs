//! The drone's rate as a node takes it in: one `sensor_msgs/Imu` per sample on
//! `disturbance/imu` (replay, relay, real-time synthesis), or a control period of them per
//! `eots_msgs/ImuBatch` on `disturbance/imu_batch` (synthesis in lockstep). A reader of the
//! disturbance subscribes both and sees samples either way, one at a time in stamp order; a
//! run has one source, so the two never interleave.

use eots_msgs::eots_msgs::ImuBatch;
use eots_msgs::sensor_msgs::Imu;
use ros2_client::{QosProfile, Subscription};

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

    /// Hands every sample that has arrived to `each`, in order; stops at its first error.
    pub fn drain<E>(&self, mut each: impl FnMut(Imu) -> Result<(), E>) -> Result<(), E> {
        while let Ok(Some((imu, _))) = self.single.take() {
            each(imu)?;
        }
        while let Ok(Some((batch, _))) = self.batch.take() {
            for imu in batch.samples {
                each(imu)?;
            }
        }
        Ok(())
    }
}
