"""The simulated house, robot and fruit behind the robot interface (pybullet)."""

from sim_world._quiet import quiet_c_output

with quiet_c_output():
    import pybullet  # noqa: F401  (imported once here so its banner goes nowhere)
