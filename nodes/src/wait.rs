//! Sleeping until one of several subscriptions has data, or a deadline: a mio poll over the
//! readers, which ros2-client registers as event sources (edge triggered: after a wake-up the
//! caller drains every reader it cares about).

use std::time::Duration;

use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token, Waker, event::Source};

use crate::runtime::NodeError;

pub struct Waiter {
    poll: Poll,
    events: Events,
    next_token: usize,
}

impl Waiter {
    pub fn new() -> Result<Self, NodeError> {
        Ok(Self {
            poll: Poll::new()?,
            events: Events::with_capacity(16),
            next_token: 0,
        })
    }

    /// Wake up when `source` (a subscription) has data.
    pub fn watch(&mut self, source: &mut impl Source) -> Result<(), NodeError> {
        self.poll
            .registry()
            .register(source, Token(self.next_token), Interest::READABLE)?;
        self.next_token += 1;
        Ok(())
    }

    /// A waker of this poll, for an event that is not a subscription (a new `/clock`).
    pub fn waker(&mut self) -> Result<Waker, NodeError> {
        let waker = Waker::new(self.poll.registry(), Token(self.next_token))?;
        self.next_token += 1;
        Ok(waker)
    }

    /// Block until something arrives or `timeout` passes. Interrupted sleeps (a signal) return
    /// early, so the caller sees its shutdown flag promptly.
    pub fn wait(&mut self, timeout: Duration) {
        let _ = self.poll.poll(&mut self.events, Some(timeout));
    }
}
