# True line-of-sight error of the simulated gimbal: the inertial angle of the payload about
# each gimbal axis, as only the simulator knows it (a real gimbal can only estimate it).
# Angles in radians (REP 103).

std_msgs/Header header  # stamp: time the error was sampled
float64 pan_rad         # LOS error about the pan axis, rad
float64 tilt_rad        # LOS error about the tilt axis, rad
