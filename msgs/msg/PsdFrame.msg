# One-sided Welch power spectral density of the line-of-sight error of one gimbal axis.
# Bin k is at frequency_hz[k] = k * frequency_resolution_hz, for k = 0, 1, ...,
# segment_length / 2 (integer division): both arrays hold segment_length / 2 + 1 values.
# SI units (REP 103).

std_msgs/Header header          # stamp: time of the newest sample in the estimate
string axis                     # "pan" or "tilt"
float64 sample_rate_hz          # rate of the analysed samples, Hz
float64 frequency_resolution_hz # bin spacing, sample_rate_hz / segment_length, Hz
uint32 segment_length           # samples per Welch segment
uint32 segments_averaged        # segments averaged into this estimate
float64[] frequency_hz          # bin frequencies, from 0 up to sample_rate_hz / 2, Hz
float64[] psd_rad2_per_hz       # one-sided PSD of the LOS error, rad^2/Hz
