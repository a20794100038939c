"""`gcs demo`: start plant + fcu, fly a scripted ~30 s profile over MAVLink as a user would, print an RMS summary.

The summary scores each segment against the target in force twice: against the plant's true attitude (its
trajectory file: what the vehicle did) and against the attitude the fcu reports (ATTITUDE: what its estimator,
noisy with plant realism on, told it). The plant flies with realism on unless `--realism off`.
"""

from __future__ import annotations

import argparse
import math
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as mav

from fcu import scenarios as fscen
from fcu.ground.contract import MASK_ATTITUDE_HOLD_ALT, Ports, text_of
from gcs import advice, scoring
from gcs.cli import UserError, about
from gcs.client import Vehicle, add_signing_flag, quat_ned, result_name, signing_key
from gcs.sitl import (
    CTRL_C_GRACE_S,
    Pair,
    add_controller_flag,
    add_pair_flags,
    add_realism_flag,
    ensure_free,
    finish_recording,
    realism_args,
    shielded,
    signing_args,
    tlog_args,
)
from gcs.telemetry import TelemetryLogger
from plant.hil import contract as hil
from plant.hil.codec import Message
from plant.runtime import args as argtypes
from plant.runtime import compiling, pacing

#: One step of the profile: (sim time s, what a user does, roll pitch yaw deg or None, joints deg or None,
#: "grab" / "release" / None).
Step = tuple[float, str, tuple[float, ...] | None, tuple[float, ...] | None, str | None]


def profile(scenario: str = "demo") -> tuple[Step, ...]:
    """The steps a user sends, from a scenario file's setpoints (the shipped "demo": plant/scenario_files/demo.toml,
    the same file `gcs run demo` flies in-process), then "end" at its duration."""
    from plant import scenario_file as sf

    s = sf.load(sf.resolve(scenario)).nominal()
    if s.commands.frame != "mavlink" or not s.commands.setpoints:
        raise ValueError(f"{s.source}: commands: the demo sends mavlink-frame setpoints")
    steps: list[Step] = [(sp.at, sp.note, sp.rpy_deg, sp.joints_deg,
                          None if sp.gripper is None else "grab" if sp.gripper else "release")
                         for sp in s.commands.setpoints]
    return (*steps, (float(s.duration), "end", None, None, None))


PROFILE = profile()


class _Segments:
    """The demo's scoring as telemetry arrives: per segment, the attitude and joint RMS against the target in force."""

    def __init__(self, tel: TelemetryLogger | None) -> None:
        self.tel = tel
        self.cur = scoring.SegmentRMS()
        self.att_target = np.zeros(3)          # rad, aerospace convention (as ATTITUDE)
        self.q_target = np.zeros(2)            # rad
        self.q_meas = np.zeros(2)

    def sample(self, m: Message) -> None:
        if self.tel is not None:
            self.tel.log_message(m)
        k = m.get_type()
        if k == "ATTITUDE":
            self.cur.attitude(np.array([m.roll, m.pitch, m.yaw]), self.att_target)
        elif k == "NAMED_VALUE_FLOAT":
            name = text_of(m.name)
            if name in ("Q1", "Q2"):
                self.q_meas[int(name[1]) - 1] = m.value
                if name == "Q2":
                    self.cur.joints(self.q_meas, self.q_target)

    def close(self, prev: tuple, t: float) -> dict:
        att, q = self.cur.result()
        self.cur = scoring.SegmentRMS()
        return {"from_s": prev[0], "to_s": t, "what": prev[1], "att_rms_deg": att, "joint_rms_deg": q}


def profile_segments(profile: tuple = PROFILE) -> list[dict]:
    """The profile's segments as flown exactly on time (the in-process replay, `fcu.scenarios` "demo"): each from
    its step's time to the next, with the targets in force, for `score_truth`."""
    segs: list[dict] = []
    att, q = (0.0, 0.0, 0.0), (0.0, 0.0)
    for (t, what, a, j, _), nxt in zip(profile[:-1], profile[1:], strict=True):
        att, q = a if a is not None else att, j if j is not None else q
        segs.append({"from_s": t, "to_s": nxt[0], "what": what, "sent_s": t, "until_s": nxt[0], "att_deg": att,
                     "q_deg": q})
    return segs


def score_truth(t_us: np.ndarray, quat: np.ndarray, q: np.ndarray, segs: list[dict]) -> None:
    """Each segment's RMS against the plant's truth, added to it (`att_rms_true_deg`, `joint_rms_true_deg`).

    t_us, quat, q: the plant's trajectory (time_usec, attitude quaternions and joint angles in the thesis' frame);
    a segment covers [sent_s, until_s) of simulated time with the targets in force `att_deg` (roll, pitch, yaw as
    sent: aerospace convention) and `q_deg`. The error is `gcs.scoring`'s (yaw wrapped), in the MAVLink frame.
    """
    from plant.frames import euler_rows
    t = np.asarray(t_us) * 1e-6
    eul = hil.euler_to_mav(euler_rows(np.ascontiguousarray(quat)))
    for s in segs:
        k = (t >= s["sent_s"]) & (t < s["until_s"])
        e = np.degrees(scoring.euler_error(eul[k], np.radians(s["att_deg"])))
        s["att_rms_true_deg"] = scoring.rms(e) if k.any() else math.nan
        s["joint_rms_true_deg"] = scoring.rms(np.degrees(q[k] - np.radians(s["q_deg"]))) if k.any() else math.nan


def _send_step(v: Vehicle, att: tuple | None, joints: tuple | None, grip: str | None) -> None:
    """One step of the profile, as a user sends it: attitude target (hold altitude), joint targets, gripper."""
    if att is not None:
        v.send(mav.MAVLink_set_attitude_target_message(0, v.sysid, hil.COMP_FCU, MASK_ATTITUDE_HOLD_ALT,
                                                       quat_ned(*att), 0.0, 0.0, 0.0, 0.0))
    if joints is not None:
        r = v.command(mav.MAV_CMD_DO_SET_ACTUATOR, math.radians(joints[0]) / math.pi,
                      math.radians(joints[1]) / math.pi, math.nan, math.nan, math.nan, math.nan, 0.0)
        if r != mav.MAV_RESULT_ACCEPTED:
            raise UserError(advice.explain("joint targets", result_name(r), v.reason))
    if grip is not None:
        r = v.command(mav.MAV_CMD_DO_GRIPPER, 1.0, 1.0 if grip == "grab" else 0.0)
        if r != mav.MAV_RESULT_ACCEPTED:
            raise UserError(advice.explain(grip, result_name(r), v.reason))


def _say_rate(v: Vehicle, told: int, quiet: bool) -> int:
    """Print the fcu's STATUSTEXTs about falling behind real time (and being back) heard since index `told`."""
    for text in v.statustexts[told:]:
        if not quiet and text.startswith((pacing.RATE_SLOW, pacing.RATE_BACK)):
            print(f"  {text}", flush=True)
    return len(v.statustexts)


def fly_profile(v: Vehicle, quiet: bool = False, tel: TelemetryLogger | None = None) -> list[dict]:
    """Send the profile's commands at their simulated times; returns per-segment RMS of the tracking errors as the
    fcu reports them (ATTITUDE, NAMED_VALUE_FLOAT Q1/Q2), and each segment's span of simulated time from the send
    of its step (`sent_s`) to the next (`until_s`) with the targets in force (`att_deg`, `q_deg`) for
    `score_truth`.

    tel: a `gcs.telemetry.TelemetryLogger` that every message heard is also logged to (the `mav` panel lines).
    """
    segs: list[dict] = []
    scorer = _Segments(tel)
    att_deg: tuple[float, ...] = (0.0, 0.0, 0.0)
    q_deg: tuple[float, ...] = (0.0, 0.0)
    sent = 0.0

    def t_sim() -> float:
        a = v.last.get("ATTITUDE")
        return -1.0 if a is None else a.time_boot_ms * 1e-3

    v.on_message = scorer.sample
    told = len(v.statustexts)
    for i, (t, what, att, joints, grip) in enumerate(PROFILE):
        while t_sim() < t:
            v.poll(0.05)
            told = _say_rate(v, told, quiet)
        now = t_sim()
        if i > 0:
            segs.append({**scorer.close(PROFILE[i - 1], t), "sent_s": sent, "until_s": now, "att_deg": att_deg,
                         "q_deg": q_deg})
        if att is None and joints is None and grip is None:
            break
        if not quiet:
            print(f"  t={now:5.1f} s  {what}")
        sent = now
        _send_step(v, att, joints, grip)
        if att is not None:
            scorer.att_target = np.radians(att)
            att_deg = att
        if joints is not None:
            scorer.q_target = np.radians(joints)
            q_deg = joints
    v.on_message = None
    return segs


def _run(args: argparse.Namespace) -> int:
    ports = ensure_free(args, "gcs demo")     # before anything is created: an existing recording stays untouched
    fcu_signing = signing_args(args)
    keep = args.keep_logs or args.log_dir is not None
    if args.log_dir is not None:
        logs = Path(args.log_dir)
        try:
            logs.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise UserError(f"--log-dir {args.log_dir}: {exc.strerror or exc}") from None
    else:
        logs = Path(tempfile.mkdtemp(prefix="quadarm-demo-"))
    failed = True                             # a failure keeps the logs (and says where); Ctrl-C does not
    try:
        code = _fly(args, ports, logs, keep, fcu_signing)
        failed = False
        return code
    except KeyboardInterrupt:
        failed = False
        raise
    finally:
        if keep or (failed and any(logs.iterdir())):
            print(f"  demo: logs {'kept ' if keep else ''}in {logs}", flush=True)
        else:
            shutil.rmtree(logs, ignore_errors=True)


def _fly(args: argparse.Namespace, ports: Ports, logs: Path, keep: bool, fcu_signing: list[str]) -> int:
    """The demo itself: start the pair with its logs in `logs`, fly the profile, print the summary."""
    from gcs import viewer
    traj, summary = logs / "plant-trajectory.npy", logs / "plant-summary.json"
    vs = viewer.start(args)
    pair = Pair(ports, args.instance, plant_args=["--speed", args.speed, "--status-s", "0", *realism_args(args),
                                                  "--trajectory", str(traj), "--summary", str(summary),
                                                  *vs.child_args("plant")],
                fcu_args=["--status-s", "0", *vs.child_args("fcu"), *tlog_args(args), *fcu_signing],
                log_dir=logs, what="gcs demo")
    print(f"quadarm demo: starting plant + fcu (speed {args.speed}; plant realism {'on' if args.realism else 'off'}"
          + (f"; logs in {logs})" if keep else ")"))
    if vs.web_url:
        print(f"  web viewer at {vs.web_url}")
    rec = vs.recorder("gcs")
    tel = rec.attach(TelemetryLogger) if rec is not None else None
    t0 = time.monotonic()
    grace = 0.0
    flown = False
    try:
        pair.start()
        with Vehicle("127.0.0.1", ports.api, hil.system_id(args.instance),
                     signing_key=signing_key(args)) as v:
            flown = True
            for name, value in fscen.controller_params(args.controller).items():
                got, refusal = v.param_set(name, value)
                if refusal or got != value:
                    raise UserError(f"{name} {value:g} refused: {refusal or got}")
            print(f"  vehicle {v.sysid} up; flying the ~30 s profile with the {args.controller} controller "
                  "(QGroundControl on UDP 14550 sees it live)")
            segs = fly_profile(v, tel=tel)
            nn_off = [s for s in v.statustexts if s.startswith("NN off")]
            a = v.last.get("GLOBAL_POSITION_INT")
    except KeyboardInterrupt:
        grace = CTRL_C_GRACE_S                   # Ctrl-C reached the children too: let them finish their files
        raise
    finally:
        with shielded("gcs demo"):
            codes = pair.stop(grace=grace)
            finish_recording(vs, rec, "  demo", flown=flown)
        if args.tlog and flown:
            print(f"  demo: tlog: {args.tlog}")
    with compiling.announce("gcs demo"):           # the scoring's kernels, in this process
        report = _plant_report(traj, summary, segs)
        print("  scoring: the same profile flown in-process on the clean plant gives each segment's bound", flush=True)
        try:
            clean: list[dict] | None = clean_reference(args.controller)
        except Exception as exc:                      # the summary is still worth printing without its bounds
            print(f"  (no bounds: the in-process reference failed: {type(exc).__name__}: {exc})")
            clean = None
    print(summary_table(segs, clean))
    if args.controller == "adaptive":
        print("  the adaptive NN stayed on for the whole flight" if not nn_off else
              f"  the fcu switched the NN off: {nn_off[0]}")
    key = "att_rms_true_deg" if all("att_rms_true_deg" in s for s in segs) else "att_rms_deg"
    att = [s[key] for s in segs if math.isfinite(s[key])]
    alt = f", altitude {a.relative_alt / 1000:.2f} m" if a is not None else ""
    print(f"  overall attitude RMS {math.sqrt(np.mean(np.square(att))):.2f} deg "
          f"({'true' if key == 'att_rms_true_deg' else 'as the fcu reported it'}, steps included){alt}; "
          f"{time.monotonic() - t0:.1f} s wall; processes exited {codes}")
    if report:
        print(f"  {report}")
    return 0


#: The least margin of a segment's bound over the clean plant's RMS (deg): attitude, joints. The wind and drag of
#: the plant's realism move the hanging arm too (~0.6 deg RMS in a hover whose clean figure is 0).
MARGIN_DEG = {"att": 0.5, "joint": 1.0}


def bound(clean_deg: float, what: str = "att") -> float:
    """A segment's bound: what the clean plant flies (no realism) x 1.5, and at least MARGIN_DEG more (the margin
    for wind, drag and sensor noise, and for steps sent within a poll of their time)."""
    return max(1.5 * clean_deg, clean_deg + MARGIN_DEG[what])


def clean_reference(controller: str) -> list[dict]:
    """Each segment's RMS on the clean plant: this profile flown in-process ("demo", realism off, the safety
    envelope on as over the wire) with the same controller, scored as the flight is (`score_truth`)."""
    from gcs import sim
    from plant.state import Layout
    r = sim.run("demo", controller, params={"SAF_EN": 1.0})
    lay = Layout(r.q_cmd.shape[1])
    segs = profile_segments()
    score_truth(r.time_us, r.x[:, lay.quat], r.x[:, lay.q], segs)
    return segs


def summary_table(segs: list[dict], clean: list[dict] | None) -> str:
    """The per-segment summary: attitude and joint RMS against the target in force (the plant's truth when it is
    known, else the fcu's view), each beside its bound (`bound` of the clean plant's) and ok / high."""
    def cell(v: float, ref: float | None, what: str) -> str:
        if ref is None or not math.isfinite(ref):
            return f"{v:6.2f}"
        b = bound(ref, what)
        return f"{v:6.2f} / {b:5.2f} {'ok' if v <= b else 'high'}"

    lines = ["", "  segment (s)                          attitude RMS (deg)    joint RMS (deg)",
             "                                       flown / bound         flown / bound"]
    n_ok = n = 0
    for i, s in enumerate(segs):
        att = s.get("att_rms_true_deg", s["att_rms_deg"])
        q = s.get("joint_rms_true_deg", s["joint_rms_deg"])
        ref = clean[i] if clean is not None and i < len(clean) else None
        ra = None if ref is None else ref["att_rms_true_deg"]
        rq = None if ref is None else ref["joint_rms_true_deg"]
        lines.append(f"  {s['from_s']:4.0f}-{s['to_s']:<4.0f} {s['what']:<30s} {cell(att, ra, 'att'):<19s}   "
                     f"{cell(q, rq, 'joint')}")
        if ra is not None and rq is not None and math.isfinite(att) and math.isfinite(q):
            n += 1
            n_ok += att <= bound(ra, "att") and q <= bound(rq, "joint")
    if clean is not None:
        lines.append(f"  bound: the clean plant's RMS (this profile flown in-process without realism) x 1.5, at least "
                     f"+{MARGIN_DEG['att']:g} deg (joints +{MARGIN_DEG['joint']:g}); {n_ok} of {n} segments within it")
    return "\n".join(lines)


def _plant_report(traj: Path, summary: Path, segs: list[dict]) -> str | None:
    """Score the segments against the plant's truth (its trajectory file), and one line on the plant's realism."""
    import json

    from plant.sim.trajectory import read_trajectory
    from plant.state import Layout
    if traj.exists():
        tr = read_trajectory(traj)
        lay = Layout(tr.n_links)
        score_truth(tr.t_us, tr.x[:, lay.quat], tr.x[:, lay.q], segs)
    if not summary.exists():
        return None
    r = json.loads(summary.read_text()).get("realism") or {}
    if not r.get("enabled"):
        return "plant realism off (the thesis' clean plant)"
    g = r["sensor_error_rms"]
    faults = f"; rotor faults {r['rotor_faults']}" if r["rotor_faults"] else ""
    return (f"plant realism on (seed {r['seed']}): wind {r['wind_speed_mean_m_s']:.1f} m/s mean, gusts to "
            f"{r['wind_speed_max_m_s']:.1f} (steady {' '.join(f'{v:g}' for v in r['wind_steady_ned_m_s'])} m/s "
            f"NED); fastest {r['ground_speed_max_m_s']:.1f} m/s over ground with drag; sensor error RMS gyro "
            f"{max(g['gyro_deg_s']):.2f} deg/s, attitude {max(g['attitude_deg']):.2f} deg, baro "
            f"{g['baro_alt_m']:.2f} m{faults}")


def register(sub: argparse._SubParsersAction) -> None:
    """Add `gcs demo`."""
    p = sub.add_parser("demo", help=about("demo"),
                       description="Starts the plant and the fcu, then flies attitude steps, arm motion and a "
                                   "payload grab and release by sending MAVLink commands, and prints an RMS summary.")
    add_pair_flags(p)
    p.add_argument("--speed", type=argtypes.speed_text, default="1",
                   help="plant speed: 1 (real time, default), N or max")
    add_controller_flag(p, "; set over the wire by PARAM_SET, and the fcu says so if its supervisor ever "
                           "switches the NN off")
    p.add_argument("--tlog", metavar="FILE", help="the fcu records all its MAVLink traffic to this .tlog")
    add_realism_flag(p)
    add_signing_flag(p)
    p.add_argument("--keep-logs", action="store_true",
                   help="keep the plant's and the fcu's logs, trajectory and summary (default: deleted after a "
                        "good flight, kept and named after a failed one)")
    p.add_argument("--log-dir", metavar="DIR", default=None,
                   help="write those files to DIR and keep them (default: a temporary folder)")
    from gcs import viewer
    viewer.add_flags(p, rrd_default="quadarm-demo.rrd")
    p.set_defaults(func=_run)
