//! Time as the node should see it: the wall clock, or with `use_sim_time` the latest
//! `/clock` (`rosgraph_msgs/msg/Clock`). The node's one `/clock` reader is ros2-client's
//! spinner's (patched to read the right type), as an rclcpp node's is its TimeSource's; the
//! spinner tells us of each new time and wakes our poll, so we need no reader of our own.

use std::sync::Arc;
use std::sync::atomic::{AtomicI64, Ordering};

use eots_msgs::builtin_interfaces::Time;
use eots_msgs::std_msgs::Header;

use crate::runtime::{NodeError, RosNode};
use crate::wait::Waiter;

/// Nanoseconds since the Unix epoch, from the system clock.
pub fn wall_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as i64)
        .unwrap_or(0)
}

/// No `/clock` yet.
const NONE: i64 = i64::MIN;

/// The node's clock.
pub struct NodeClock {
    /// The latest `/clock`, ns ([`NONE`] before the first), set on the spinner's thread; `None`
    /// on the wall clock.
    sim: Option<Arc<AtomicI64>>,
    seen_ns: i64,
}

impl NodeClock {
    /// On sim time, every `/clock` also wakes `waiter`.
    pub fn new(node: &mut RosNode, waiter: &mut Waiter) -> Result<Self, NodeError> {
        let sim = if node.use_sim_time() {
            let latest = Arc::new(AtomicI64::new(NONE));
            let waker = waiter.waker()?;
            let set = Arc::clone(&latest);
            node.node.on_sim_time(move |t| {
                set.store(t.to_nanos(), Ordering::Release);
                let _ = waker.wake();
            });
            Some(latest)
        } else {
            None
        };
        Ok(Self { sim, seen_ns: NONE })
    }

    /// The sim time if it moved since the last call.
    pub fn poll(&mut self) -> Option<i64> {
        let t = self.sim.as_ref()?.load(Ordering::Acquire);
        (t != NONE && t != self.seen_ns).then(|| {
            self.seen_ns = t;
            t
        })
    }

    /// Now, ns: the last `/clock` on sim time (`None` until one has arrived), else the wall clock.
    pub fn now_ns(&mut self) -> Option<i64> {
        match &self.sim {
            Some(latest) => Some(latest.load(Ordering::Acquire)).filter(|t| *t != NONE),
            None => Some(wall_ns()),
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
