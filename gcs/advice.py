"""What to do about a vehicle's refusal: the advice `gcs` prints after the reason the fcu gave (its STATUSTEXT)."""

from __future__ import annotations

import re

#: (pattern of the fcu's reason, what the user can do). The first match wins; patterns follow fcu/ground's texts.
ADVICE: tuple[tuple[str, str], ...] = (
    (r"disarm refused: in flight", "to disarm in flight anyway (the vehicle falls): gcs disarm --force"),
    (r"joint (\d) target .* beyond \+-(\d+) deg",
     "give joint targets within the limit (ARM_QMAX): gcs send-joints Q1 Q2"),
    (r"OFFBOARD refused: no attitude setpoint",
     "OFFBOARD needs setpoints streaming (newer than 1 s, as PX4): gcs send-attitude R P Y --stream --offboard"),
    (r"OFFBOARD refused: attitude setpoint .* old",
     "its setpoints stopped (older than COM_OF_LOSS_T); OFFBOARD needs them streaming: gcs send-attitude R P Y "
     "--stream --offboard"),
    (r"OFFBOARD refused: (position|velocity|acceleration|yaw) setpoint",
     "this vehicle flies attitude setpoints only (SET_ATTITUDE_TARGET), not SET_POSITION_TARGET_*: stream one "
     "with gcs send-attitude R P Y --stream --offboard"),
    (r"scenario running", "this fcu flies a scripted scenario (started with --scenario) and takes no ground commands "
                          "that change its state; start it without --scenario (gcs sitl) to fly it yourself"),
    (r"Arming denied: no plant", "the fcu hears no plant on its HIL link: start the pair with `gcs sitl`, or the "
                                 "plant on the port the fcu's --plant names"),
    (r"Arming denied: no attitude", "the plant has not sent a state yet: wait a second and arm again"),
    (r"Arming denied: tilt", "the vehicle is tilted beyond SAF_PREARM_TILT: after a crash, `gcs reset` returns it "
                             "to its start state"),
    (r"Arming denied: joint \d at", "a joint rests beyond ARM_QMAX (on its mechanical stop after a crash): "
                                    "`gcs reset` returns the vehicle to its start state"),
    (r"Arming denied: .* on the ground", "the vehicle does not stand on its landing gear (the arm or a rotor is on "
                                         "the ground): `gcs reset` returns it to its start state"),
    (r"reset refused: armed", "disarm first (gcs disarm; in flight it needs --force), or reset anyway: "
                              "gcs reset --force"),
    (r"unknown parameter", "`gcs param list` shows every name"),
    (r"attitude target refused: \|q\|", "send a unit quaternion (gcs send-attitude takes degrees)"),
    (r"thrust .* not in \[0,1\]", "--thrust is a fraction of the maximum in [0, 1] (hover is about 0.34)"),
    (r"gripper", "the gripper is instance 1 (gcs grab / gcs release)"),
)

#: What a non-accepted MAV_RESULT means when the fcu gave no reason.
RESULT_MEANING: dict[str, str] = {
    "DENIED": "the fcu refused it in its present state",
    "TEMPORARILY_REJECTED": "the fcu is busy: try again in a moment",
    "UNSUPPORTED": "this fcu does not implement that command",
    "FAILED": "the fcu could not carry it out (its console says why)",
    "IN_PROGRESS": "the fcu is still carrying it out",
    "CANCELLED": "the command was cancelled",
}


def advise(reason: str | None) -> str | None:
    """The advice for a refusal's reason, or None when we have none to add."""
    if not reason:
        return None
    for pattern, text in ADVICE:
        if re.search(pattern, reason):
            return text
    return None


def explain(what: str, result: str, reason: str | None) -> str:
    """One message for a refused request: what was asked, the result, the vehicle's reason, what to do."""
    why = reason or RESULT_MEANING.get(result, "no reason given")
    tip = advise(reason)
    return f"{what}: {result} — {why}" + (f". {tip[0].upper()}{tip[1:]}" if tip else "")
