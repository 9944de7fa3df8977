//! What the DDS tests of the nodes share: a test participant on a domain of the test's own.

#![allow(dead_code)]

use ros2_client::{MessageTypeName, Name, Node, NodeName, NodeOptions, QosProfile, Subscription};

use eots_nodes::runtime::dds_context;

/// A ros2-client node named `name` on `ROS_DOMAIN_ID = domain` (set for this test process and
/// its children: each test binary runs one DDS test, on its own domain, so tests running at the
/// same time cannot hear each other).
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
        &eots_nodes::topics::loop_stream_reader(false),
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
