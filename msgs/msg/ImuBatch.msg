# Consecutive samples of one IMU stream in one message: a high-rate stream (the simulated drone's
# 10 kHz body rate) sent a control period at a time, so that a loop which needs every sample pays
# one DDS message per period, not one per sample (PX4 batches its gyro FIFO the same way, in
# SensorGyroFifo). Each sample is a whole sensor_msgs/Imu: its own stamp, frame, attitude and
# rates, SI units (REP 103).

sensor_msgs/Imu[] samples  # in stamp order; the next batch goes on after the last sample
