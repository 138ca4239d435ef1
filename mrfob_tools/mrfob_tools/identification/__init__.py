"""Identification of the actuator (J_m and friction) from a recorded bag."""
