# A piston wave-maker motion: a command to the paddle, or (on /wavemaker/piston) the motion
# the paddle actually made. SI units; displacement from the paddle's rest position.

builtin_interfaces/Time stamp   # simulated time the motion refers to
float64 position                # displacement from rest along the tank (+x), m
float64 velocity                # m/s
float64[<=1] acceleration       # m/s^2; empty when not given (optional)
