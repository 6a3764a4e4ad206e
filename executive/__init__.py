"""The task executive: CLI, runner, tree factories, blackboard keys, services, run reports."""
