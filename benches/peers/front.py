"""The surge front of a peer's particles, defined as isph-r's `surge_front` sensor defines it
(src/sensors.rs), so that every code's front is measured alike: the largest x of a fluid
particle in the bed band (centre below 2.5 dx above the bed) with at least two other fluid
particles within 1.5 dx (a lone droplet ahead does not count). The bench compares the front's
advance from t = 0, so the sensor's + dx/2 drops out and is not added here.
"""
import numpy as np


def front(x, y, dx, bed):
    """x, y: the fluid particles' coordinates (arrays), dx the spacing, bed the bed's height."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    band = np.nonzero(y < bed + 2.5 * dx)[0]
    r2 = (1.5 * dx) ** 2
    for i in band[np.argsort(-x[band])]:
        d2 = (x - x[i]) ** 2 + (y - y[i]) ** 2
        if np.count_nonzero(d2 < r2) - 1 >= 2:
            return float(x[i])
    return float("nan")
