# The pressure sensors (point probes, slope-pressure probes) that sampled at one step.

std_msgs/Header header          # stamp: simulated time; frame_id: tank
PressureSensor[] sensors
