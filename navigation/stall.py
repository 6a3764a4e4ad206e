"""Stall detection for a robot driving on its wheel odometry: the wheels turn, the base does not.

A base pressed against something below the laser's plane (a fruit on the floor beside it)
spins its wheels: the odometry integrates motion that the laser does not see. Judged over
successive stretches of odometry distance. Near the laser's return straight ahead, the range
ahead must come nearer with the driven distance; further off, where a few degrees of steering
move the beams' spot along an oblique wall by more than the stretch, the whole scan must
change. Metres throughout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class StallConfig:
    """Settings.

    Attributes:
        stretch_m: Odometry distance over which a stall is judged.
        share: Near: stalled when the range ahead came less than this share of the
            stretch nearer.
        within_m: Near means the range ahead within this at both ends of the stretch.
        jump_m: Near: a range ahead that grew by this or more is no stall (what was ahead
            left the beams; a held robot's range stays).
        still_m: Far: a beam whose range changed by less than this is still (the noise is
            1 cm a reading).
        beams: Far: stalled when fewer beams than this are not still.
    """

    stretch_m: float = 0.3
    share: float = 0.3
    within_m: float = 1.0
    jump_m: float = 0.15
    still_m: float = 0.08
    beams: int = 5


class StallMonitor:
    """Feed it each tick's odometry position and scan; it says when a stretch was a stall.

    Args:
        config: Settings.
    """

    def __init__(self, config: StallConfig | None = None) -> None:
        self.config = config or StallConfig()
        self._start: tuple[float, float, float, NDArray[np.float32]] | None = None

    def reset(self) -> None:
        """Start judging afresh from the next update (after a turn, or a change of range)."""
        self._start = None

    def update(self, xy_m: tuple[float, float], ahead_m: float,
               ranges_m: NDArray[np.float32]) -> bool:
        """Whether the stretch that ends here was a stall (False until a stretch is driven).

        Args:
            xy_m: Odometry position.
            ahead_m: The range the stall is judged on near (straight ahead, or the last
                stretch's nearest return).
            ranges_m: The whole scan's ranges.
        """
        c = self.config
        if self._start is None:
            self._start = (xy_m[0], xy_m[1], ahead_m, ranges_m.copy())
            return False
        x0, y0, ahead0, ranges0 = self._start
        moved = math.dist(xy_m, (x0, y0))
        if moved < c.stretch_m:
            return False
        self._start = None
        if ahead_m <= c.within_m and ahead0 <= c.within_m:
            return ahead0 - ahead_m < c.share * moved and ahead_m - ahead0 < c.jump_m
        return int(np.count_nonzero(np.abs(ranges_m - ranges0) > c.still_m)) < c.beams
