# The wave gauges and other length sensors (surge front, column height, run-up) that sampled
# at one step.

std_msgs/Header header          # stamp: simulated time; frame_id: tank
WaveGauge[] gauges
