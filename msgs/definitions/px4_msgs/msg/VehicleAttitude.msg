# The vehicle's attitude as PX4's estimator reports it (px4_msgs, PX4 v1.14 and v1.15 field
# layout; the comments here are ours, the fields and their order are PX4's).

uint64 timestamp                # when PX4 published it, microseconds since boot

uint64 timestamp_sample         # when the raw data it is based on was taken, microseconds since boot

float32[4] q                    # the rotation from the FRD body frame to the NED earth frame, w x y z
float32[4] delta_q_reset        # how much q changed at the last estimator reset
uint8 quat_reset_counter        # counts the estimator's resets of q
