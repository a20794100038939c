"""The vehicle model: constants of the quadrotor, the serial arm, rotors and actuators (built once, never mutated).

| symbol | meaning | unit | equation |
|---|---|---|---|
| m_b, I_b | body mass, inertia about its centre of mass (body frame) | kg, kg m^2 | Table 4.2, Eq. 2.16 |
| L_i, m_i | link length and mass (thin rods) | m, kg | Table 4.3 |
| I_i | link inertia about its origin, (m L^2/12 + m L^2/4) diag[0,1,1] | kg m^2 | Eqs. 2.17-2.18 |
| s_i | link centre of mass in its own frame, [L_i/2, 0, 0] | m | Sec. 2.2.1 |
| R0_i | the constant part of iR(i-1) (q_i = 0) | - | Eqs. 2.14-2.15 |
| p_i | origin of link i in the frame of link i-1 | m | Sec. 2.2.1 |
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from plant.contact_layout import pack as contact_pack
from plant.params import VALUES

#: Constant part of 1R0 (Eq. 2.14): 1R0 = C(q1) @ P_ARM. Maps body coordinates into link-1 coordinates at q1 = 0.
P_ARM = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])


def _finite_positive(name: str, value: float, allow_zero: bool = False) -> float:
    v = float(value)
    if not np.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        need = "non-negative" if allow_zero else "positive"
        raise ValueError(f"{name} must be a finite {need} number, got {value!r}")
    return v


@dataclass(frozen=True)
class Model:
    """Constants of the quadrotor + N-link arm. Build with `default_model()` or `Model.build(...)`.

    The packed arrays (`link_R0`, `link_p`, `inertia6`) are what the compiled kernels take; they are
    derived here once, in one place.
    """

    m_b: float
    I_b: np.ndarray                   # (3, 3) kg m^2, body frame
    link_mass: np.ndarray             # (N,) kg
    link_length: np.ndarray           # (N,) m
    b: float                          # N s^2
    d: float                          # m
    K_d: float                        # N m s^2
    I_r: float                        # kg m^2
    k_i: float                        # N m s
    wn_arm: float                     # rad/s
    zeta_arm: float                   # -
    g: float                          # m/s^2
    omega_max: float                  # rad/s
    tau_max: float                    # N m
    gear_h: float                     # m
    gear_w: float = VALUES["gear_w"]          # m
    mu_ground: float = VALUES["mu_ground"]    # -
    q_stop: float = VALUES["q_stop"]          # rad, every joint's stops at +-q_stop (inf: none)
    # derived
    link_R0: np.ndarray = field(init=False, repr=False)   # (N, 3, 3)
    link_p: np.ndarray = field(init=False, repr=False)    # (N, 3)
    inertia6: np.ndarray = field(init=False, repr=False)  # (N+1, 6, 6) spatial inertias about link origins, Eq. 2.4
    rotor: np.ndarray = field(init=False, repr=False)     # [b, d, K_d, I_r, k_i, omega_max]
    arm_act: np.ndarray = field(init=False, repr=False)   # [wn, zeta, tau_max]
    contact: np.ndarray = field(init=False, repr=False)   # packed ground contact and joint stops (plant.contact)

    @staticmethod
    def build(
        m_b: float = VALUES["m_b"],
        I_b: np.ndarray | None = None,
        link_mass: np.ndarray | list[float] | None = None,
        link_length: np.ndarray | list[float] | None = None,
        **kw: float,
    ) -> Model:
        """A model with the thesis' values unless told otherwise; validates every argument."""
        if I_b is None:
            I_b = np.diag([VALUES["Ib_xx"], VALUES["Ib_yy"], VALUES["Ib_zz"]])
        if link_mass is None:
            link_mass = [VALUES["m1"], VALUES["m2"]]
        if link_length is None:
            link_length = [VALUES["L1"], VALUES["L2"]]
        names = ("b", "d", "K_d", "I_r", "k_i", "wn_arm", "zeta_arm", "g", "omega_max", "tau_max", "gear_h",
                 "gear_w", "mu_ground", "q_stop")
        unknown = set(kw) - set(names)
        if unknown:
            raise ValueError(f"unknown model parameter(s): {sorted(unknown)}; known: {list(names)}")
        vals = {n: kw.get(n, VALUES[n]) for n in names}
        return Model(m_b=m_b, I_b=np.asarray(I_b, dtype=float), link_mass=np.asarray(link_mass, dtype=float),
                     link_length=np.asarray(link_length, dtype=float), **vals)

    def __post_init__(self) -> None:
        _finite_positive("m_b", self.m_b)
        I_b = np.array(self.I_b, dtype=float)
        if I_b.shape != (3, 3) or not np.all(np.isfinite(I_b)):
            raise ValueError(f"I_b must be a finite 3x3 matrix, got shape {I_b.shape}")
        if not np.allclose(I_b, I_b.T) or np.any(np.linalg.eigvalsh(I_b) <= 0):
            raise ValueError("I_b must be symmetric positive definite")
        lm = np.array(self.link_mass, dtype=float).reshape(-1)
        ll = np.array(self.link_length, dtype=float).reshape(-1)
        if lm.size < 1 or lm.shape != ll.shape:
            raise ValueError(f"link_mass and link_length must be equal-length, non-empty; got {lm.size}, {ll.size}")
        for i, (m, L) in enumerate(zip(lm, ll, strict=True)):
            _finite_positive(f"link_mass[{i}]", m)
            _finite_positive(f"link_length[{i}]", L)
        for name in ("b", "d", "K_d", "I_r", "k_i", "wn_arm", "zeta_arm", "omega_max", "tau_max", "gear_h"):
            _finite_positive(name, getattr(self, name))
        _finite_positive("g", self.g, allow_zero=True)
        _finite_positive("gear_w", self.gear_w, allow_zero=True)
        _finite_positive("mu_ground", self.mu_ground, allow_zero=True)
        if not (0.0 < self.q_stop <= math.pi or self.q_stop == math.inf):
            raise ValueError(f"q_stop must be in (0, pi] rad, or inf for joints without stops (to validate the free "
                             f"dynamics), got {self.q_stop!r}")
        n = lm.size
        R0 = np.empty((n, 3, 3))
        p = np.zeros((n, 3))
        I6 = np.zeros((n + 1, 6, 6))
        I6[0] = spatial_inertia(self.m_b, np.zeros(3), I_b)
        for i in range(n):
            R0[i] = P_ARM if i == 0 else np.eye(3)
            if i > 0:
                p[i] = [ll[i - 1], 0.0, 0.0]
            L, m = ll[i], lm[i]
            I_o = (m * L * L / 12.0 + m * L * L / 4.0) * np.diag([0.0, 1.0, 1.0])   # Eqs. 2.17-2.18
            I6[i + 1] = spatial_inertia_origin(m, np.array([L / 2.0, 0.0, 0.0]), I_o)
        for k, v in (("I_b", I_b), ("link_mass", lm), ("link_length", ll), ("link_R0", R0), ("link_p", p),
                     ("inertia6", I6),
                     ("rotor", np.array([self.b, self.d, self.K_d, self.I_r, self.k_i, self.omega_max])),
                     ("arm_act", np.array([self.wn_arm, self.zeta_arm, self.tau_max])),
                     ("contact", contact_pack(np.full(n, self.q_stop), ll, self.gear_h, self.gear_w, self.d,
                                              self.mu_ground))):
            v.setflags(write=False)
            object.__setattr__(self, k, v)

    @property
    def n_links(self) -> int:
        return int(self.link_mass.size)

    @property
    def m_total(self) -> float:
        """Mass of body and arm, kg (4.54 for the thesis' vehicle)."""
        return float(self.m_b + self.link_mass.sum())

    @property
    def omega_hover(self) -> float:
        """Rotor speed at which four rotors carry m_total g, rad/s (~927)."""
        return float(np.sqrt(self.m_total * self.g / (4.0 * self.b)))


def skew(v: np.ndarray) -> np.ndarray:
    """The cross-product matrix of v (Eq. 2.5): skew(a) @ b = a x b."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def spatial_inertia_origin(m: float, s: np.ndarray, I_o: np.ndarray) -> np.ndarray:
    """6x6 spatial inertia [[I_o, h~], [h~^T, m 1]] with h = m s (Eq. 2.4); I_o is about the frame origin."""
    h = m * np.asarray(s, dtype=float)
    out = np.zeros((6, 6))
    out[:3, :3] = I_o
    out[:3, 3:] = skew(h)
    out[3:, :3] = skew(h).T
    out[3:, 3:] = m * np.eye(3)
    return out


def spatial_inertia(m: float, c: np.ndarray, I_c: np.ndarray) -> np.ndarray:
    """6x6 spatial inertia of a body of mass m, centre of mass c, inertia I_c about its centre (parallel axis)."""
    c = np.asarray(c, dtype=float)
    I_o = np.asarray(I_c, dtype=float) + m * (np.dot(c, c) * np.eye(3) - np.outer(c, c))
    return spatial_inertia_origin(m, c, I_o)


def default_model() -> Model:
    """The thesis' vehicle: Tables 4.1-4.3 with a 2-link arm."""
    return Model.build()
