"""pybullet, imported once with its build-time banner silenced so that it cannot mix with ours.

The simulator's modules import it from here; ``sim_world`` itself imports nothing of it, so
that the robot interface's types load without a simulator.
"""

from sim_world._quiet import quiet_c_output

with quiet_c_output():
    import pybullet
    from pybullet_utils import bullet_client

__all__ = ["bullet_client", "pybullet"]
