"""The vehicle's physical parameters: one table with units and sources (thesis Tables 4.1-4.3)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Param:
    """One physical constant: symbol, value (SI), unit and where it comes from."""

    name: str
    value: float
    unit: str
    source: str
    description: str


#: Every physical constant of the plant. The model is built from this table only.
PARAMETERS: tuple[Param, ...] = (
    Param("m_b", 4.34, "kg", "Table 4.2", "quadrotor body mass"),
    Param("Ib_xx", 0.0820, "kg m^2", "Table 4.2", "body inertia about x_b"),
    Param("Ib_yy", 0.0845, "kg m^2", "Table 4.2", "body inertia about y_b"),
    Param("Ib_zz", 0.1377, "kg m^2", "Table 4.2", "body inertia about z_b"),
    Param("I_r", 40.887e-6, "kg m^2", "Table 4.2", "rotor moment of inertia"),
    Param("b", 1.2953e-5, "N s^2", "Table 4.2", "thrust coefficient, T_i = b w_i^2"),
    Param("d", 0.315, "m", "Table 4.2", "arm length, centre of mass to rotor"),
    Param("K_d", 1.0368e-7, "N m s^2", "Table 4.2", "drag (yaw) moment coefficient"),
    Param("g", 9.81, "m/s^2", "Table 4.2", "gravitational acceleration"),
    Param("m1", 0.1, "kg", "Table 4.3", "link 1 mass"),
    Param("m2", 0.1, "kg", "Table 4.3", "link 2 mass"),
    Param("L1", 0.5, "m", "Table 4.3", "link 1 length"),
    Param("L2", 0.5, "m", "Table 4.3", "link 2 length"),
    Param("k_i", 0.001, "N m s", "Table 4.1", "rotor actuator gain, w_dot = -(k_i/I_r)(w - w_c), Eq. 4.1"),
    Param("wn_arm", 150.0, "rad/s", "Table 4.1", "arm actuator natural frequency, Eq. 4.2"),
    Param("zeta_arm", 1.0, "-", "Table 4.1", "arm actuator damping ratio, Eq. 4.2"),
    Param("omega_max", 1600.0, "rad/s", "spec: HIL contract", "largest rotor speed command"),
    Param("tau_max", 5.0, "N m", "spec: HIL contract", "largest joint torque command"),
    Param("gear_h", 1.1, "m", "spec: ground", "landing-gear height: the feet's depth below the body origin"),
    Param("gear_w", 0.25, "m", "spec: ground", "landing-gear half-spread: feet at body [+-w, +-w, -gear_h]"),
    Param("mu_ground", 0.8, "-", "spec: ground", "Coulomb friction coefficient of every contact with the ground"),
    Param("q_stop", 2.6179938779914944, "rad", "spec: joint stops",
          "mechanical stop of every joint at +-150 deg (outside the fcu's +-120 deg command limit)"),
)

VALUES: dict[str, float] = {p.name: p.value for p in PARAMETERS}
