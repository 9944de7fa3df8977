"""The stabilization controller in rclpy: the baseline the node benchmark compares ours with.

Same loop as nodes/src/bin/stabilization_controller/main.rs (PI(LPF) LEAD by Tustin, saturation,
conditional-integration anti-windup; gains of launch_configs/paper.yaml), same topics and QoS:
one effort command per gyro sample. Runs until SIGINT. `--lockstep`: the loop streams' QoS of
lockstep (transient local); without it, real time's (volatile), as the suite's nodes offer.
"""
import math
import signal
import sys

import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64MultiArray

LOOP_HZ = 1000.0
LIMIT_NM = 0.5
GAINS = {  # kp, integrator_hz, boost_hz, lead_zero_hz, lead_pole_hz
    "pan": (0.27, 30.0, 8.0, 20.0, 60.0),
    "tilt": (0.116, 20.0, 12.0, 30.0, 90.0),
}


class Axis:
    def __init__(self, kp, fi, fb, fz, fp):
        self.kp, self.wi, self.wb = kp, 2 * math.pi * fi, 2 * math.pi * fb
        self.dt = 1.0 / LOOP_HZ
        wz, wp, k = 2 * math.pi * fz, 2 * math.pi * fp, 2.0 / self.dt
        self.b0, self.b1 = (wz + k) * wp / wz, (wz - k) * wp / wz
        self.a0, self.a1 = wp + k, wp - k
        self.pi = [0.0, 0.0]  # state, previous input
        self.boost = [0.0, 0.0]
        self.x1 = self.y1 = 0.0

    def update(self, e):
        pi_next = self.pi[0] + 0.5 * self.dt * (e + self.pi[1])
        u1 = e + self.wi * pi_next
        boost_next = self.boost[0] + 0.5 * self.dt * (u1 + self.boost[1])
        u2 = u1 + self.wb * boost_next
        u3 = (self.b0 * u2 + self.b1 * self.x1 - self.a1 * self.y1) / self.a0
        raw = self.kp * u3
        torque = max(-LIMIT_NM, min(LIMIT_NM, raw))
        if not (torque != raw and e * raw > 0.0):
            self.pi = [pi_next, e]
            self.boost = [boost_next, u1]
        self.x1, self.y1 = u2, u3
        return torque


def main():
    rclpy.init()
    node = rclpy.create_node("stabilization_controller")
    durability = (DurabilityPolicy.TRANSIENT_LOCAL if "--lockstep" in sys.argv
                  else DurabilityPolicy.VOLATILE)
    loop_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=2000,
                          reliability=ReliabilityPolicy.RELIABLE, durability=durability)
    pub = node.create_publisher(Float64MultiArray, "/gimbal/effort_command", loop_qos)
    axes = [Axis(*GAINS["pan"]), Axis(*GAINS["tilt"])]

    def on_gyro(msg):
        w = msg.angular_velocity
        out = Float64MultiArray()
        out.data = [axes[0].update(-w.z), axes[1].update(-w.y)]
        pub.publish(out)

    node.create_subscription(Imu, "/gimbal/gyro", on_gyro, loop_qos)
    signal.signal(signal.SIGINT, lambda *_: rclpy.try_shutdown())
    signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())
    try:
        rclpy.spin(node)
    except Exception:  # shutdown from the signal handler ends spin with an exception
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
