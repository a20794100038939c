"""The recording's names, the one set every logger, the viewer and the readers use: the `sim_time` timeline, the
entity paths (world NED, vehicle FRD), the plot paths and leaves (`true`, `cmd`, `mav`, `nn`, `gyro`), colours."""

from __future__ import annotations

APP_ID = "quadarm"
TIMELINE = "sim_time"                      # duration timeline, = time_usec (exact: logged as timedelta64[us])

# --- entity paths ---------------------------------------------------------------------------------------------
WORLD = "/world"                     # NED, static ViewCoordinates RIGHT_HAND_Z_DOWN
GROUND = "/world/ground"             # grid at z = 0 (static)
AXES = "/world/axes"                 # N, E, D arrows at home (static)
TRAIL = "/world/trail"               # one point per scene frame; the blueprint shows the last TRAIL_S seconds
VEHICLE = "/world/vehicle"           # Transform3D: FRD body -> NED world
CHASE = "/world/chase"               # Transform3D: the vehicle's position only (the 3D view's origin follows it)
BODY = "/world/vehicle/body"         # box (static, in FRD)
BOOMS = "/world/vehicle/booms"       # centre -> rotors (static)
ROTORS = "/world/vehicle/rotors"     # four discs at +-d on the body axes (static)
ARM = "/world/vehicle/arm"           # line strip: joint 1 ... end effector (FRD)
PAYLOAD = "/world/vehicle/payload"   # a point at the end effector while held
WIND_ARROW = "/world/chase/wind"     # the wind at the vehicle (NED, 1 m per m/s), with plant realism on
PLOTS = "/plots"
EULER_AXES = ("roll", "pitch", "yaw")
RATE_AXES = ("p", "q", "r")
MOMENT_AXES = ("x", "y", "z")
LOG = "/log"                         # text events (STATUSTEXT)
TRUE, CMD, MAV, NN = "true", "cmd", "mav", "nn"
MEAS = "gyro"                        # what the fcu receives from the plant's sensors (noisy with realism on)
TRAIL_S = 20.0                       # s of path shown behind the vehicle


def euler_path(axis: str, leaf: str) -> str:
    return f"{PLOTS}/euler/{axis}/{leaf}"


def rate_path(axis: str, leaf: str) -> str:
    return f"{PLOTS}/rates/{axis}/{leaf}"


def joint_path(i: int, leaf: str) -> str:
    return f"{PLOTS}/joints/q{i + 1}/{leaf}"


def delta_path(axis: str, leaf: str) -> str:
    return f"{PLOTS}/delta/{axis}/{leaf}"


ROTORS_PLOT = f"{PLOTS}/rotors"
TORQUES_PLOT = f"{PLOTS}/torques"
SIGMA1_PLOT = f"{PLOTS}/sigma1"
SIGMA2_PLOT = f"{PLOTS}/sigma2"
LOAD_PLOT = f"{PLOTS}/load"
ALTITUDE_PLOT = f"{PLOTS}/altitude"
WIND_PLOT = f"{PLOTS}/wind"

# colours: one per axis / rotor; truth drawn wide, commands and telemetry thin
AXIS_RGB = ((230, 60, 60), (60, 170, 60), (60, 100, 230))
ROTOR_RGB = ((230, 60, 60), (60, 170, 60), (60, 100, 230), (200, 150, 30))
LEAF_RGB = {TRUE: (40, 110, 220), CMD: (240, 140, 20), MAV: (120, 120, 120), NN: (200, 40, 160),
            MEAS: (0, 165, 150)}
LEAF_WIDTH = {TRUE: 2.0, CMD: 1.5, MAV: 1.0, NN: 1.5, MEAS: 1.0}
