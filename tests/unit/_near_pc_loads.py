"""The geometries and loads next to Pc that the near-Pc tests of `mfpt` (test_near_pc.py)
and `mfpt_contact` (test_contact_mfpt_near_pc.py) share."""
import numpy as np

from noisecontact.contact import Cone, FlatPunch, Sphere

GEOMS = {
    "sphere": Sphere(100e-6, 1e6, 0.04),
    "flat": FlatPunch(50e-6, 1e6, 0.04),
    "cone": Cone(10.0, 1e6, 0.04),
}
# 1 - P/Pc down to the smallest a float load allows (2^-53: the float below 1)
Q = np.array([1e-6, 1e-9, 1e-12, 1e-15, 2.0**-53])
S = 1.0 - Q
Q = 1.0 - S  # the loads' exact distances to Pc (1 - 1e-15 is not exactly 1e-15 away)
