# One pressure sensor's reading.

string name                     # the sensor's name in the case file
geometry_msgs/Point position    # where it measures, m, in header.frame_id (y = 0)
float64 pressure                # gauge pressure (relative to the atmosphere), Pa
