//! Time as the node should see it: the wall clock, or with `use_sim_time` the latest
//! `/clock` (`rosgraph_msgs/msg/Clock`). We subscribe `/clock` ourselves with the right type:
//! ros2-client's spinner reads it as `builtin_interfaces/msg/Time`, which no ROS publisher sends.

use eots_msgs::builtin_interfaces::Time;
use eots_msgs::rosgraph_msgs::Clock;
use eots_msgs::std_msgs::Header;
use ros2_client::Subscription;

use crate::runtime::{NodeError, RosNode};
use crate::topics;

/// Nanoseconds since the Unix epoch, from the system clock.
pub fn wall_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as i64)
        .unwrap_or(0)
}

/// The node's clock.
pub struct NodeClock {
    sim: Option<Subscription<Clock>>,
    latest_sim_ns: Option<i64>,
}

impl NodeClock {
    pub fn new(node: &mut RosNode) -> Result<Self, NodeError> {
        let sim = if node.use_sim_time() {
            Some(node.subscription::<Clock>(
                topics::CLOCK,
                Clock::TYPE_NAME,
                topics::reliable_reader(10),
            )?)
        } else {
            None
        };
        Ok(Self {
            sim,
            latest_sim_ns: None,
        })
    }

    /// The subscription to register with a [`crate::wait::Waiter`], if on sim time.
    pub fn subscription(&mut self) -> Option<&mut Subscription<Clock>> {
        self.sim.as_mut()
    }

    /// Read whatever `/clock` messages arrived; returns the sim time if it moved.
    pub fn poll(&mut self) -> Option<i64> {
        let sub = self.sim.as_ref()?;
        let mut moved = None;
        while let Ok(Some((clock, _))) = sub.take() {
            let t = clock.clock.to_nanos();
            self.latest_sim_ns = Some(t);
            moved = Some(t);
        }
        moved
    }

    /// Now, ns: the last `/clock` on sim time (`None` until one has arrived), else the wall clock.
    pub fn now_ns(&mut self) -> Option<i64> {
        if self.sim.is_some() {
            self.poll();
            self.latest_sim_ns
        } else {
            Some(wall_ns())
        }
    }

    pub fn is_sim(&self) -> bool {
        self.sim.is_some()
    }
}

/// A header stamped `t_ns` in `frame_id`.
pub fn header(t_ns: i64, frame_id: &str) -> Header {
    Header {
        stamp: Time::from_nanos(t_ns).unwrap_or_default(),
        frame_id: frame_id.to_string(),
    }
}
