"""Pure navigation: occupancy grids, inflation, A*, particle filter, path following.

No py_trees, no pybullet, no torch (a test enforces it).
"""
