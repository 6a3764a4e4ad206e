"""Errors of perception that the command line reports as bad input (no torch import here)."""


class DatasetError(ValueError):
    """A training folder is not in the images/ + captions.jsonl format."""


class CheckpointError(ValueError):
    """A checkpoint is missing, corrupt, or of another architecture or width."""
