# Line-of-sight jitter statistics of one gimbal axis over a sliding window, published
# periodically by the LOS analyzer. Angles in radians, times in seconds (REP 103).

std_msgs/Header header          # stamp: time of the newest sample in the window
string axis                     # "pan" or "tilt"
float64 window_s                # length of the window, s
uint64 sample_count             # samples in the window
float64 los_rms_rad             # jitter RMS over the window, about the window's mean, rad
float64 los_peak_rad            # largest |LOS error - window mean| in the window, rad
float64 los_mean_rad            # mean LOS error over the window, rad
float64 los_rms_since_start_rad # jitter RMS over every sample since the analyzer started, rad
uint64 gap_count                # gaps detected in the input stream since start
uint64 rejected_count           # samples refused since start (NaN, time going backwards)
