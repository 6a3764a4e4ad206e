"""Pure perception: speech, parsing, text encoder, TI-GAN, proposals, similarity, tracking.

No py_trees, no pybullet (a test enforces it).
"""
