"""What the vehicle is asked to do at one control step: the attitude, thrust and joint target (thesis frames).

- `euler` is the raw attitude command (phi, theta, psi), rad. With `filtered=True` (ground-tool targets, the
  thesis' phi2/phi3) it passes through the first-order command filter of time constant SMC_TAU_F, which starts
  at the measured attitude on the first step after a reset, is discretised exactly and supplies varphi_c_dot =
  (raw - filtered)/tau_f and varphi_c_ddot = -varphi_c_dot/tau_f. With `filtered=False` (the thesis' phi1) the
  command is used as given, with the analytic `euler_dot` and `euler_ddot` (zeros if not given).
- `thrust`: None means "no thrust in the target": hold altitude (ALT_HOLD = 1, altitude captured when the hold
  engages) or fly the thesis' open-loop trim T = m g / max(cos phi cos theta, ALT_COS_MIN) (ALT_HOLD = 0). A
  number in [0, 1] is the collective thrust as a fraction of the maximum 4 b omega_max^2.
- `q`, `q_dot`: joint targets (rad, clipped to +-ARM_QMAX) and their rates (rad/s, for the D term of Eq. 3.32).
- `gripper`: passed through to the plant (the HIL contract's gripper channel).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from fcu.layouts import TARGET


@dataclass(frozen=True)
class Target:
    """What the vehicle is asked to do at one control step (thesis frames, SI; see the module docstring)."""

    euler: np.ndarray                          # rad, raw attitude command (phi, theta, psi)
    filtered: bool = True
    euler_dot: np.ndarray | None = None        # rad/s, used only when not filtered
    euler_ddot: np.ndarray | None = None       # rad/s^2, used only when not filtered
    thrust: float | None = None                # fraction of the maximum thrust, or None (hold / trim)
    q: np.ndarray = field(default_factory=lambda: np.zeros(2))       # rad
    q_dot: np.ndarray = field(default_factory=lambda: np.zeros(2))   # rad/s
    gripper: bool = False

    def packed(self) -> np.ndarray:
        """The kernel's target vector (`fcu.layouts.TARGET`)."""
        zero = np.zeros(3)
        return TARGET.pack(len(self.q), euler=self.euler,
                           euler_dot=zero if self.euler_dot is None else self.euler_dot,
                           euler_ddot=zero if self.euler_ddot is None else self.euler_ddot,
                           filtered=1.0 if self.filtered else 0.0,
                           thrust=np.nan if self.thrust is None else self.thrust, q=self.q, q_dot=self.q_dot)

    @cached_property
    def vector(self) -> np.ndarray:
        """`packed()`, computed once per target and read-only (a held target is packed once, not every step)."""
        t = self.packed()
        t.setflags(write=False)
        return t


def level_target(n_links: int = 2) -> Target:
    """The start-up target: level attitude (filtered), hold altitude, arm at q = 0 (docs/spec/wire.md)."""
    return Target(euler=np.zeros(3), q=np.zeros(n_links), q_dot=np.zeros(n_links))
