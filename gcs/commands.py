"""The `gcs` commands that talk to a running fcu's API port: targets, arm, modes, gripper, parameters, watch."""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable
from pathlib import Path

from pymavlink.dialects.v20 import common as mav

from fcu.ground.contract import (
    FORCE_DISARM,
    MAIN_OFFBOARD,
    MAIN_STABILIZED,
    MASK_IGNORE_RATES,
    MASK_IGNORE_THRUST,
    text_of,
)
from fcu.ground.params import GROUND_PARAMS
from fcu.params import PARAMS, f32_text, shown, span
from gcs import advice, sinks, watch
from gcs.cli import UserError, about
from gcs.client import Vehicle, add_signing_flag, connect, quat_ned, result_name
from plant.hil import ids as hil
from plant.hil.codec import Message
from plant.runtime import args as argtypes
from plant.suggest import did_you_mean

#: Every parameter a vehicle serves, by name (the controller's table and the ground link's): units, descriptions.
BY_NAME = {p.name: p for p in PARAMS + GROUND_PARAMS}
STREAM_HZ = 20.0                 # `send-attitude --stream`: PX4 wants OFFBOARD setpoints at >= 2 Hz; we send 20


def _ack(v: Vehicle, what: str, result: int) -> int:
    """Print an accepted command; a refused one is a UserError with the vehicle's reason and what to do."""
    if result == mav.MAV_RESULT_ACCEPTED:
        print(f"{what}: ACCEPTED")
        return 0
    raise UserError(advice.explain(what, result_name(result), v.reason))


def _send_attitude(args: argparse.Namespace) -> int:
    if args.thrust is not None and not (0.0 <= args.thrust <= 1.0):
        raise UserError(f"--thrust must be in [0, 1] (hover is about 0.34), got {args.thrust}")
    if args.offboard and args.stream is None:
        args.stream = math.inf                   # OFFBOARD needs setpoints that keep coming: stream until Ctrl-C
    with connect(args) as v:
        _check_tilt(v, args.roll, args.pitch)
        q = quat_ned(args.roll, args.pitch, args.yaw)
        mask = MASK_IGNORE_RATES | (MASK_IGNORE_THRUST if args.thrust is None else 0)
        target = mav.MAVLink_set_attitude_target_message(0, v.sysid, hil.COMP_FCU, mask, q, 0.0, 0.0, 0.0,
                                                         float(args.thrust or 0.0))
        n0 = len(v.statustexts)
        v.send(target)

        def shows(m: Message) -> bool:
            return m.get_type() == "ATTITUDE_TARGET" and max(abs(a - b) for a, b in zip(m.q, q, strict=True)) < 1e-4

        m = v.wait_for(lambda m: shows(m) or m.get_type() == "STATUSTEXT", 1.0)
        if m is None or m.get_type() == "STATUSTEXT":
            why = v.statustexts[n0:]
            raise UserError(advice.explain("attitude target", "refused", why[-1]) if why else
                            "attitude target: the vehicle's ATTITUDE_TARGET does not show it within 1 s")
        thr = "hold altitude" if args.thrust is None else f"thrust {args.thrust:g}"
        print(f"attitude target roll {args.roll:g} pitch {args.pitch:g} yaw {args.yaw:g} deg, {thr}: "
              "in force (ATTITUDE_TARGET)", flush=True)
        if args.stream is not None:
            _stream(v, target, args.stream, args.offboard)
    return 0


def _stream(v: Vehicle, target: mav.MAVLink_message, seconds: float, offboard: bool) -> None:
    """Send the target at STREAM_HZ for seconds (inf: until Ctrl-C); with offboard, switch to OFFBOARD first."""
    if offboard:
        v.send(target)                           # the setpoint OFFBOARD needs is the one just sent: fresh
        r = v.command(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, MAIN_OFFBOARD, 0)
        if r != mav.MAV_RESULT_ACCEPTED:
            raise UserError(advice.explain("mode offboard", result_name(r), v.reason))
        print("mode offboard: ACCEPTED (the vehicle falls back to a level hold COM_OF_LOSS_T after the stream "
              "stops)", flush=True)
    until = "Ctrl-C" if math.isinf(seconds) else f"{seconds:g} s"
    print(f"streaming it at {STREAM_HZ:g} Hz until {until}", flush=True)
    end, sent = time.monotonic() + seconds, 0
    nxt = time.monotonic()
    try:
        while (now := time.monotonic()) < end:
            if now >= nxt:
                v.send(target)
                sent += 1
                nxt += 1.0 / STREAM_HZ
            for m in v.poll(max(0.0, min(nxt, end) - time.monotonic())):
                if m.get_type() == "STATUSTEXT":
                    print(f"[{text_of(m.text)}]", flush=True)
    except KeyboardInterrupt:
        pass
    print(f"stream stopped after {sent} setpoints", flush=True)


def _check_tilt(v: Vehicle, roll_deg: float, pitch_deg: float) -> None:
    """Refuse, before sending, a target whose tilt is beyond the vehicle's limit (SAF_TILT_MAX, with SAF_EN on)."""
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, math.cos(math.radians(roll_deg))
                                                * math.cos(math.radians(pitch_deg))))))
    if v.param_get("SAF_EN") < 0.5:
        return
    limit = v.param_get("SAF_TILT_MAX")
    if tilt > limit + 1e-3 and tilt > 90.0:
        raise UserError(f"roll {roll_deg:g}, pitch {pitch_deg:g} deg is a tilt of {tilt:.1f} deg: upside down, beyond "
                        f"any tilt limit (SAF_TILT_MAX is at most 90, now {limit:g}); not sent")
    if tilt > limit + 1e-3:
        raise UserError(f"roll {roll_deg:g}, pitch {pitch_deg:g} deg is a tilt of {tilt:.1f} deg, beyond the vehicle's "
                        f"tilt limit of {limit:g} deg (SAF_TILT_MAX); not sent. To fly it, raise the limit first: "
                        f"gcs param set SAF_TILT_MAX {min(90, math.ceil(tilt))}")


def _send_joints(args: argparse.Namespace) -> int:
    with connect(args) as v:
        r = v.command(mav.MAV_CMD_DO_SET_ACTUATOR, math.radians(args.q1) / math.pi, math.radians(args.q2) / math.pi,
                      math.nan, math.nan, math.nan, math.nan, 0.0)
        return _ack(v, f"joint targets q1 {args.q1:g} q2 {args.q2:g} deg", r)


def _arm(args: argparse.Namespace) -> int:
    with connect(args) as v:
        return _ack(v, "arm", v.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0))


def _disarm(args: argparse.Namespace) -> int:
    with connect(args) as v:
        return _ack(v, "disarm" + (" (forced)" if args.force else ""),
                    v.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0.0, FORCE_DISARM if args.force else 0.0))


def _reset(args: argparse.Namespace) -> int:
    with connect(args) as v:
        r = v.command(mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1.0, 0.0, 0.0, 0.0, 0.0,
                      FORCE_DISARM if args.force else 0.0, 0.0)
        _ack(v, "reset" + (" (forced)" if args.force else ""), r)
        done = v.wait_for(lambda m: m.get_type() == "STATUSTEXT" and text_of(m.text).startswith("reset at"), 2.0)
        print(f"vehicle: {text_of(done.text)}" if done is not None else
              "the vehicle has not said it is back at its start state within 2 s (`gcs watch` shows it)")
    return 0


def _mode(args: argparse.Namespace) -> int:
    main = {"stabilized": MAIN_STABILIZED, "offboard": MAIN_OFFBOARD}[args.mode]
    with connect(args) as v:
        return _ack(v, f"mode {args.mode}", v.command(mav.MAV_CMD_DO_SET_MODE,
                                                      mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, 0))


def _gripper(args: argparse.Namespace) -> int:
    grab = args.command == "grab"
    with connect(args) as v:
        return _ack(v, args.command, v.command(mav.MAV_CMD_DO_GRIPPER, 1.0, 1.0 if grab else 0.0))


def _param(args: argparse.Namespace) -> int:
    """`gcs param list | get NAME | set NAME VALUE | save FILE | load FILE`."""
    n = {"list": 0, "get": 1, "set": 2, "save": 1, "load": 1}[args.action]
    if len(args.args) != n:
        usage = {"list": "nothing more", "get": "NAME", "set": "NAME VALUE", "save": "FILE", "load": "FILE"}
        raise UserError(f"param {args.action} takes {usage[args.action]}")
    if args.action in ("save", "load"):
        _check_file(args.action, args.args[0])           # before the vehicle is asked anything
    with connect(args) as v:
        actions: dict[str, Callable[..., int]] = {"list": _param_list, "get": _param_get, "set": _param_set,
                                                  "save": _param_save, "load": _param_load}
        return actions[args.action](v, *args.args)


def _check_file(action: str, path: str) -> None:
    """A parameter file that cannot be read (load) or written (save): one line saying why (UserError)."""
    f = Path(path)
    if action == "load" and not f.is_file():
        raise UserError(f"cannot load {path}: " + ("it is a folder" if f.is_dir() else "no such file")
                        + " (`gcs param save FILE` writes one)")
    if action == "save":
        where = f.parent if str(f.parent) else Path(".")
        if f.is_dir():
            raise UserError(f"cannot save to {path}: it is a folder; give a file name, e.g. {f / 'params.txt'}")
        if not where.is_dir():
            raise UserError(f"cannot save to {path}: the folder {where} does not exist (create it first, or save "
                            "elsewhere)")


def _param_list(v: Vehicle) -> int:
    for i, name, value in v.param_list():
        print(f"{i:3d}  {_param_line(name, value)}")
    return 0


def _param_get(v: Vehicle, name: str) -> int:
    name = _name(name)
    try:
        print(_param_line(name, v.param_get(name)))
    except UserError as exc:
        raise UserError(_unknown(name, exc)) from None
    return 0


def _param_set(v: Vehicle, name: str, text: str) -> int:
    try:
        value = float(text)
    except ValueError:
        raise UserError(f"param set: {text!r} is not a number") from None
    name = _name(name)
    try:
        got, refusal = v.param_set(name, value)
    except UserError as exc:
        raise UserError(_unknown(name, exc)) from None
    if refusal and "unknown parameter" in refusal:
        raise UserError(_unknown(name, UserError(refusal)))
    if refusal:
        p = BY_NAME.get(name)
        in_force = f"{name} = {f32_text(got)}" if p is None else f"{name} = {shown(p, got)}; it takes {span(p)}"
        raise UserError(advice.explain(f"param set {name} {text}", "refused", refusal) + f" (in force: {in_force})")
    print(f"{_param_line(name, got)}  (echoed)")
    return 0


def _param_save(v: Vehicle, path: str) -> int:
    from fcu.ground.params import ParamStore
    store = ParamStore()
    for _, name, value in v.param_list():
        if name in store.index:
            store.values[name] = value
    try:
        store.save(path, v.sysid)
    except OSError as exc:
        raise UserError(f"cannot save to {path}: {exc.strerror or exc}") from None
    print(f"saved {len(store)} parameters to {path}")
    return 0


def _param_load(v: Vehicle, path: str) -> int:
    from fcu.ground.params import ParamStore
    store = ParamStore()
    try:
        names = store.load(path)
    except (OSError, ValueError) as exc:
        raise UserError(str(exc)) from None
    answers = v.param_set_many({name: store.values[name] for name in names})     # pipelined: one round trip
    for name in names:
        got, refusal = answers[name]
        if refusal:
            raise UserError(f"{refusal} (in force: {name} = {f32_text(got)})")
    print(f"loaded {len(names)} parameters from {path}")
    return 0


def _param_line(name: str, value: float) -> str:
    """NAME = value unit  description (from the table this gcs knows; a name it does not know: the value alone)."""
    p = BY_NAME.get(name)
    if p is None:
        return f"{name:<16s} = {f32_text(value)}"
    return f"{name:<16s} = {shown(p, value):<22s}  {p.description}"


def _name(name: str) -> str:
    """A parameter name as typed, upper-cased when that is a name of the table (MAVLink names are case-sensitive)."""
    return name.upper() if name.upper() in BY_NAME else name


def _unknown(name: str, exc: UserError) -> str:
    """The message for a parameter the vehicle did not answer: with the closest names of the table, if unknown."""
    if name in BY_NAME:
        return str(exc)
    hint = did_you_mean(name, BY_NAME, n=3)
    return (f"no parameter {name!r} on the vehicle" + (f"; {hint}" if hint else "")
            + " (`gcs param list` shows them all)")


def add_connection_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", default="127.0.0.1", help="the fcu's address (default 127.0.0.1)")
    p.add_argument("--port", type=argtypes.port, default=None, help="the fcu's API port (default 14580 + instance)")
    p.add_argument("--instance", type=argtypes.instance, default=0,
                   help="vehicle instance N (port 14580+N, system 1+N)")
    p.add_argument("--timeout", type=argtypes.positive_seconds, default=3.0,
                   help="seconds to wait for the vehicle (default 3)")
    add_signing_flag(p)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the vehicle commands."""
    p = sub.add_parser("send-attitude", help=about("send-attitude"),
                       description="Send SET_ATTITUDE_TARGET to a running fcu and wait until its ATTITUDE_TARGET "
                                   "shows it. Angles in degrees, MAVLink convention (roll right wing down +, pitch "
                                   "nose up +, yaw clockwise from above +). In STABILIZED the target holds until "
                                   "the next one; OFFBOARD wants targets that keep coming (PX4's rule): --stream "
                                   "sends it at 20 Hz, --offboard also switches to OFFBOARD once it is in force.")
    p.add_argument("roll", type=argtypes.angle_deg("roll", 180),
                   help="roll target (deg within ±180, right wing down +)")
    p.add_argument("pitch", type=argtypes.angle_deg("pitch", 90), help="pitch target (deg within ±90, nose up +)")
    p.add_argument("yaw", type=argtypes.angle_deg("yaw", 180),
                   help="yaw target (deg within ±180, clockwise from above +)")
    p.add_argument("--thrust", type=argtypes.finite, default=None,
                   help="collective thrust as a fraction of the maximum (hover ~0.34); default: hold altitude")
    p.add_argument("--stream", type=argtypes.positive_seconds, nargs="?", const=math.inf, default=None,
                   metavar="SECONDS", help=f"keep sending the target at {STREAM_HZ:g} Hz for SECONDS (no value: until "
                   "Ctrl-C), as OFFBOARD needs")
    p.add_argument("--offboard", action="store_true",
                   help="switch to OFFBOARD once the target is in force, and stream it (until Ctrl-C unless --stream "
                   "SECONDS); when the stream stops, the fcu falls back to a level hold after COM_OF_LOSS_T")
    p.set_defaults(func=_send_attitude)
    p = sub.add_parser("send-joints", help=about("send-joints"),
                       description="Send the arm's joint targets (MAV_CMD_DO_SET_ACTUATOR) to a running fcu and "
                                   "print its COMMAND_ACK.")
    p.add_argument("q1", type=argtypes.finite, help="joint 1 target (deg; + swings the arm left)")
    p.add_argument("q2", type=argtypes.finite, help="joint 2 target (deg)")
    p.set_defaults(func=_send_joints)
    sub.add_parser("arm", help=about("arm"),
                   description="Arm the vehicle (MAV_CMD_COMPONENT_ARM_DISARM) and print the fcu's COMMAND_ACK."
                   ).set_defaults(func=_arm)
    p = sub.add_parser("disarm", help=about("disarm"),
                       description="Disarm the vehicle: rotors and joints stop. Refused in flight unless --force "
                                   "(the vehicle then falls).")
    p.add_argument("--force", action="store_true", help="disarm in flight (PX4's force value 21196)")
    p.set_defaults(func=_disarm)
    p = sub.add_parser("reset", help=about("reset"),
                       description="Reset the vehicle (MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, param1 = 1: reboot the "
                                   "autopilot): the fcu returns to its start state and asks the plant over the HIL "
                                   "link to return to its own (hovering at 10 m, or on the ground with "
                                   "--on-ground); simulated time runs on, so recordings stay one timeline. Refused "
                                   "while armed unless --force.")
    p.add_argument("--force", action="store_true", help="reset while armed (the vehicle is put back at once)")
    p.set_defaults(func=_reset)
    p = sub.add_parser("mode", help=about("mode"),
                       description="Set the flight mode (MAV_CMD_DO_SET_MODE). stabilized: the fcu holds the last "
                                   "target it was sent. offboard: as in PX4, targets must keep coming; when they "
                                   "stop for COM_OF_LOSS_T the fcu falls back to level hold.")
    p.add_argument("mode", type=str.lower, choices=("stabilized", "offboard"),
                   help="the mode to switch to (any case: OFFBOARD, offboard)")
    p.set_defaults(func=_mode)
    sub.add_parser("grab", help=about("grab"),
                   description="Close the gripper (MAV_CMD_DO_GRIPPER): the payload at the end effector is held "
                               "from now on.").set_defaults(func=_gripper)
    sub.add_parser("release", help=about("release"),
                   description="Open the gripper (MAV_CMD_DO_GRIPPER): a held payload is let go."
                   ).set_defaults(func=_gripper)
    p = sub.add_parser("param", help=about("param"),
                       description="Read and write the fcu's parameters over the MAVLink parameter protocol. list: "
                                   "every parameter; get NAME; set NAME VALUE (refused outside its min/max, the "
                                   "value in force is printed); save FILE / load FILE: a QGroundControl-style "
                                   "parameter file.")
    p.add_argument("action", type=str.lower, choices=("list", "get", "set", "save", "load"), help="what to do")
    p.add_argument("args", nargs="*", help="NAME, NAME VALUE or FILE, as the action needs")
    p.set_defaults(func=_param)
    p = sub.add_parser("watch", help=about("watch"),
                       description="Print a running fcu's attitude, altitude, mode and STATUSTEXTs as they come; "
                                   "with --rerun (or --rrd/--connect/--web) also log its streams into rerun.")
    p.add_argument("--rerun", action="store_true", help="also stream it into rerun: the native viewer unless "
                   "--connect/--rrd/--web say where (use the run's --recording-id to join a `gcs sitl` recording)")
    p.add_argument("--seconds", type=argtypes.positive_seconds, default=None, help="stop after this many seconds")
    sinks.add_flags(p)
    p.set_defaults(func=watch.run)
    for name in ("send-attitude", "send-joints", "arm", "disarm", "reset", "mode", "grab", "release", "param", "watch"):
        add_connection_flags(sub.choices[name])
