//! What the DDS tests of the nodes share: a test participant on a domain of the test's own.

#![allow(dead_code)]

use ros2_client::{MessageTypeName, Name, Node, NodeName, NodeOptions, QosProfile, Subscription};

use eots_nodes::runtime::dds_context;

/// A ros2-client node named `name` on `ROS_DOMAIN_ID = domain` (set for this test process and
/// its children: nextest runs every test in a process of its own, and each DDS test has a domain
/// of its own, so tests running at the same time cannot hear each other).
pub fn test_node(name: &str, domain: &str) -> Node {
    // SAFETY: set before this test opens DDS or starts threads that read the environment.
    unsafe { std::env::set_var("ROS_DOMAIN_ID", domain) };
    dds_context()
        .unwrap()
        .new_node(
            NodeName::new("/", name).unwrap(),
            NodeOptions::new().enable_rosout(false),
        )
        .unwrap()
}

/// The topic `name` (absolute) of type `package/msg/type_name` with `qos`.
pub fn topic(
    node: &Node,
    name: &str,
    package: &str,
    type_name: &str,
    qos: &QosProfile,
) -> ros2_client::dds::rustdds::Topic {
    node.create_topic(
        &Name::parse(name).unwrap(),
        MessageTypeName::new(package, type_name),
        qos,
    )
    .unwrap()
}

/// A subscription to `name` as the suite's loop readers make it.
pub fn loop_reader<M: serde::de::DeserializeOwned + 'static>(
    node: &mut Node,
    name: &str,
    package: &str,
    type_name: &str,
) -> Subscription<M> {
    let t = topic(
        node,
        name,
        package,
        type_name,
        &eots_nodes::contract::topics::loop_stream_reader(false),
    );
    node.create_subscription::<M>(&t, None).unwrap()
}

/// Runs `node`'s spinner on a thread of its own: what keeps its view of the graph (matched
/// subscriptions, `get_subscription_count`) up to date.
pub fn spin(node: &mut Node) {
    let spinner = node.spinner().unwrap();
    std::thread::spawn(move || futures::executor::block_on(spinner.spin()));
}

/// A child process killed when dropped: a failing test leaves no node running.
pub struct KillOnDrop(pub std::process::Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        if matches!(self.0.try_wait(), Ok(None)) {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

/// Waits (up to 30 s) until `publisher` of `node` has matched a subscription: the node under
/// test has discovered us and subscribed, so what we publish from now on reaches it.
pub fn wait_for_subscriber<M: serde::Serialize>(
    node: &Node,
    publisher: &ros2_client::Publisher<M>,
    what: &str,
) {
    let until = std::time::Instant::now() + std::time::Duration::from_secs(30);
    while publisher.get_subscription_count(node) == 0 {
        assert!(
            std::time::Instant::now() < until,
            "nothing subscribed {what} within 30 s"
        );
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
}
