# What one solver step did.

builtin_interfaces/Time stamp   # simulated time at the end of the step
uint64 step                     # step number, 1-based
float64 time                    # simulated time at the end of the step, s (full precision)
float64 dt                      # time step, s
uint32 solver_iterations        # iterations of the pressure solve
float64 residual                # relative residual of the pressure solve
uint32 particle_count           # fluid + wall + dummy particles
float64 wall_time               # wall-clock time of the step, s
uint64 rejected_inputs          # external inputs (piston commands) refused so far
