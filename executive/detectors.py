"""The detectors a mission can run, named once (the tree, the CLI and the evaluation check them).

``imagination``: the robot that imagines the described object and matches boxes against the
pictures. ``closed-set``: the evaluation's baseline, a classifier of the training classes
scoring boxes for the command's object word, nothing imagined. A light module: importing it
loads no model.
"""

DETECTORS = ("imagination", "closed-set")
