# Consecutive samples of a body's angular rate (and attitude) in one message: the simulated
# drone's 10 kHz stream a control period at a time in lockstep, so that the loop pays one DDS
# message per period for it, not ten, and a period of it (about 700 bytes for 10 samples) fits
# one datagram on an Ethernet link. Sample i is the sensor_msgs/Imu with header (stamp[i],
# header.frame_id), angular_velocity[i], orientation[i] where orientation is not empty (else
# unknown: orientation_covariance[0] = -1), zero rate and attitude covariances, and no linear
# acceleration (unknown). SI units, REP 103 (base_link: x roll, y pitch, z yaw).

std_msgs/Header header                    # frame_id: every sample's; stamp: the first sample's
builtin_interfaces/Time[] stamp           # each sample's time, in order
geometry_msgs/Vector3[] angular_velocity  # each sample's rate, rad/s
geometry_msgs/Quaternion[] orientation    # each sample's attitude, or empty: unknown
