"""The simulated house, robot and fruit behind the robot interface (pybullet).

Importing the package loads no simulator: ``sim_world.interface`` and ``sim_world.house``
are plain data; pybullet comes in with ``sim_world.world``, ``robot`` and ``dataset``.
"""
