"""Stop on a signal, the wall-clock pacing both lockstep shells use (spin windows), and the real-time watch."""

from __future__ import annotations

import math
import signal
from collections import deque

SPIN_S = 0.0005                  # wall: busy-poll window before sleeping (an idle vCPU takes ~50 µs to wake)


class Stop:
    """Set by SIGINT / SIGTERM: the loop finishes the step it is in and exits with a summary."""

    def __init__(self) -> None:
        self.requested = False
        signal.signal(signal.SIGINT, self._set)
        signal.signal(signal.SIGTERM, self._set)

    def _set(self, signum: int, frame: object) -> None:
        self.requested = True


RATE_WINDOW_S = 5.0              # wall: the span a rate is measured over
RATE_SLOW_BELOW = 0.9            # a rate below this fraction of the requested speed over the window: said
RATE_BACK_ABOVE = 0.95           # ... and said again when back above this fraction over the window
RATE_SAMPLE_S = 0.1              # wall: one sample of (wall, simulated time) per this much wall time
RATE_GAP_S = 2.0                 # wall: no step for this long (a stall, said as such): the window starts over
RATE_SLOW = "running at"         # how the messages start (a ground tool can pick them out of the STATUSTEXTs)
RATE_BACK = "back at"


def times_real(x: float) -> str:
    """A speed factor for people: 0.42x, 1x, 4x."""
    return f"{x:.2f}x" if x < 0.995 else f"{x:.3g}x" if x < 100 else f"{x:.0f}x"


class RateWatch:
    """Whether simulated time keeps up with the requested speed: a message when it falls behind and when it is back.

    step(wall_s, sim_s) is fed the wall clock and the simulated time (both seconds) at each step; it returns
    "running at 0.42x real time: the machine is busy" when simulated time advanced at less than RATE_SLOW_BELOW
    of `speed` over the last RATE_WINDOW_S of wall time, then "back at 1x real time" once it advanced at more
    than RATE_BACK_ABOVE of it over a window; otherwise None. A stall (no step for RATE_GAP_S) or simulated time
    going back (a new plant) starts the window over. speed inf (--speed max) never says anything.
    """

    def __init__(self, speed: float, window_s: float = RATE_WINDOW_S, slow_below: float = RATE_SLOW_BELOW,
                 back_above: float = RATE_BACK_ABOVE, sample_s: float = RATE_SAMPLE_S, gap_s: float = RATE_GAP_S
                 ) -> None:
        self.speed = speed
        self.window_s, self.slow_below, self.back_above = window_s, slow_below, back_above
        self.sample_s, self.gap_s = sample_s, gap_s
        self.slow = False
        self.rate: float | None = None          # the last window's rate, x real time
        self._samples: deque[tuple[float, float]] = deque()
        self._last_wall = -math.inf

    def step(self, wall_s: float, sim_s: float) -> str | None:
        if not math.isfinite(self.speed) or self.speed <= 0:
            return None
        gap = wall_s - self._last_wall
        if gap < self.sample_s:
            return None
        self._last_wall = wall_s
        s = self._samples
        if s and (gap > self.gap_s or sim_s < s[-1][1]):
            s.clear()
        s.append((wall_s, sim_s))
        while len(s) > 1 and wall_s - s[1][0] >= self.window_s:
            s.popleft()
        w0, t0 = s[0]
        span = wall_s - w0
        if span < self.window_s:
            return None
        self.rate = (sim_s - t0) / span
        frac = self.rate / self.speed
        now = times_real(self.rate)
        if not self.slow and frac < self.slow_below:         # at most 50 characters: one STATUSTEXT
            self.slow = True
            return f"{RATE_SLOW} {now} real time: the machine is busy" if self.speed == 1 else \
                f"{RATE_SLOW} {now}, not {times_real(self.speed)}: the machine is busy"
        if self.slow and frac > self.back_above:
            self.slow = False
            return f"{RATE_BACK} {now} real time" + ("" if self.speed == 1 else f" ({times_real(self.speed)} asked)")
        return None
