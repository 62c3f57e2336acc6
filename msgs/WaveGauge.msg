# One length-measuring sensor's reading, m.
#   wave_gauge:    free-surface elevation above the still-water level at position.x
#   surge_front:   leading edge of the water along the bed, measured from position.x
#   column_height: top of the water at the wall line x = position.x, above the bed
#   run_up:        highest water on the slope above the still-water level

string name                     # the sensor's name in the case file
string kind                     # one of the kinds above
geometry_msgs/Point position    # the sensor's reference point, m, in header.frame_id (y = 0)
float64 value                   # m
