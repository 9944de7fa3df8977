# One control period of a bench identification experiment (the eots identifier node): what it
# commanded, what it measured, and which experiment the period belongs to. The offline fit
# (`eots identify EXPERIMENT.mcap`) reads these back. SI units (REP 103).

std_msgs/Header header  # stamp: the gyro sample the command was computed from
string axis             # "pan" or "tilt"
string phase            # rest, ramp, sine, hold, brake, coast or done
uint32 index            # which ramp, sine or hold of its phase, from 0
bool settling           # sine: its first two periods; hold: the first half of each direction
float64 target_rad_s    # hold: the rate held, rad/s; 0 otherwise
float64 torque_nm       # torque commanded for the period, N·m
float64 rate_rad_s      # gyro rate the command was computed from, rad/s
float64 angle_rad       # joint angle the command was computed from, rad
