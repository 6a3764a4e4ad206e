"""py_trees behaviours: thin wrappers between the robot, the services and the blackboard."""
