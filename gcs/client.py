"""A small MAVLink ground client for the `gcs` commands: connect, wait for the vehicle, command with ACK, params."""

from __future__ import annotations

import argparse
import math
import socket
import time
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mav

from fcu.ground import signing
from fcu.ground.contract import API_PORT
from fcu.ground.params import decode
from gcs.cli import UserError
from plant import euler321
from plant.hil import codec as hilcodec
from plant.hil import ids as hil
from plant.hil.codec import Message
from plant.runtime.link import Address, Link

PRESENCE_S = 3.0
RESULT_NAMES = {v: k.replace("MAV_RESULT_", "") for k, v in vars(mav).items()
                if k.startswith("MAV_RESULT_") and isinstance(v, int) and k != "MAV_RESULT_ENUM_END"}


class Vehicle:
    """A connection to one fcu's API port: `udpout` style (we bind any free port and send to the fcu)."""

    def __init__(self, host: str = "127.0.0.1", port: int = API_PORT, sysid: int = 1, timeout: float = PRESENCE_S,
                 on_message: Callable[[object], None] | None = None, signing_key: bytes | None = None) -> None:
        remote, local = route(host, port)
        self.addr: Address = (remote, port)
        self.sysid = sysid
        self.link = Link((local, 0), hil.GCS_SYSTEM, hil.GCS_COMPONENT, "gcs client")
        if signing_key is not None:                 # sign what we send; check what the fcu sends
            signing.enable(self.link.mav, signing_key, link_id=0)
        self.on_message = on_message
        self.last: dict[str, Message] = {}
        self.statustexts: list[str] = []
        self.reason: str | None = None      # the STATUSTEXT that came with the last command's COMMAND_ACK
        self.named: dict[str, float] = {}   # the latest value of each NAMED_VALUE_FLOAT
        self.heard_at: dict[str, float] = {}   # wall (monotonic) time each message type was last heard
        self._hb = 0.0
        self.connect(timeout)

    def close(self) -> None:
        self.link.close()

    def __enter__(self) -> Vehicle:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def send(self, msg: mav.MAVLink_message) -> None:
        self.link.send(hilcodec.pack_message(self.link.mav, msg), self.addr)

    def heartbeat(self) -> None:
        signing.refresh_timestamp(self.link.mav)
        self.send(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0,
                                                mav.MAV_STATE_ACTIVE, 3))
        self._hb = time.monotonic()

    def poll(self, timeout: float) -> list:
        """Frames from the vehicle within timeout (one read); keeps our heartbeat going at 1 Hz."""
        if time.monotonic() - self._hb > 1.0:
            self.heartbeat()
        frames, addr = self.link.recv(timeout)
        out = []
        for m in frames:
            if m.get_srcSystem() != self.sysid:
                continue
            kind = m.get_type()
            self.last[kind] = m
            self.heard_at[kind] = time.monotonic()
            if kind == "STATUSTEXT":
                self.statustexts.append(_text(m.text))
            elif kind == "NAMED_VALUE_FLOAT":
                self.named[_text(m.name)] = float(m.value)
            if self.on_message is not None:
                self.on_message(m)
            out.append(m)
        return out

    def connect(self, timeout: float) -> None:
        """Send our heartbeat first; any message from the fcu is its presence."""
        self.heartbeat()
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.poll(min(0.2, max(0.0, end - time.monotonic()))):
                return
            self.heartbeat()
        raise UserError(f"no answer from a vehicle at udp {self.addr[0]}:{self.addr[1]} within {timeout:g} s"
                        + (self.signing_hint() or self.v1_hint() or " — start one with `gcs sitl`"))

    def v1_hint(self) -> str:
        """Why nothing is heard when the peer speaks MAVLink 1 only: '' when it is not that."""
        if self.link.counters.v1_frames > 0 and self.link.counters.frames_in == 0:
            return (" — it speaks MAVLink 1 only, and gcs speaks MAVLink 2 (signing and several messages need it): "
                    "switch that link of the vehicle to MAVLink 2")
        return ""

    def signing_hint(self) -> str:
        """Why a vehicle that is heard may ignore us, from the signing counters: '' when signing is not the cause."""
        s = self.link.mav.signing
        if s.secret_key is None and s.sig_count > 0:
            return (" — the vehicle signs its frames (MAVLink 2 signing) and ignores unsigned commands: give its key "
                    "with --signing-key FILE (or --signing-passphrase TEXT)")
        if s.secret_key is not None and s.badsig_count > 0 and s.goodsig_count == 0:
            return " — the vehicle's frames are signed with another key: check --signing-key / --signing-passphrase"
        if s.secret_key is not None and s.reject_count > 0 and s.goodsig_count == 0:
            return (" — the vehicle does not sign its frames (it was started without a key): drop --signing-key / "
                    "--signing-passphrase, or restart it with the key")
        return ""

    def wait_for(self, pred: Callable[[Message], bool], timeout: float) -> Message | None:
        """The first message satisfying pred within timeout, or None."""
        end = time.monotonic() + timeout
        while (left := end - time.monotonic()) > 0:
            for m in self.poll(min(0.1, left)):
                if pred(m):
                    return m
        return None

    def command(self, command: int, *params: float, timeout: float = 1.5, tries: int = 3) -> int:
        """COMMAND_LONG with retries until its COMMAND_ACK; returns the MAV_RESULT (UserError on silence).

        A refusal's reason (the STATUSTEXT the fcu sends in the COMMAND_ACK's datagram) is left in `self.reason`.
        """
        p = list(params) + [0.0] * (7 - len(params))
        self.reason = None
        for attempt in range(tries):
            n0 = len(self.statustexts)
            self.send(mav.MAVLink_command_long_message(self.sysid, hil.COMP_FCU, command, attempt, *p))
            ack = self.wait_for(lambda m: m.get_type() == "COMMAND_ACK" and m.command == command, timeout / tries)
            if ack is not None:
                if ack.result != mav.MAV_RESULT_ACCEPTED and len(self.statustexts) > n0:
                    self.reason = self.statustexts[-1]
                return int(ack.result)
        raise UserError(f"no COMMAND_ACK for command {command} from udp {self.addr[0]}:{self.addr[1]}"
                        + self.signing_hint())

    def param_get(self, name: str, timeout: float = 1.5) -> float:
        """One parameter's value (PARAM_REQUEST_READ by name)."""
        for _ in range(3):
            self.send(mav.MAVLink_param_request_read_message(self.sysid, hil.COMP_FCU, name.encode(), -1))
            m = self.wait_for(lambda m: m.get_type() == "PARAM_VALUE" and _text(m.param_id) == name, timeout / 3)
            if m is not None:
                return _value(m)
        why = next((s for s in reversed(self.statustexts) if name in s), "no PARAM_VALUE")
        raise UserError(f"{name}: {why}" + self.signing_hint())

    def param_set(self, name: str, value: float, timeout: float = 1.5) -> tuple[float, str | None]:
        """PARAM_SET; returns (the value in force as echoed, the refusal text if it was refused)."""
        n0 = len(self.statustexts)
        for _ in range(3):
            self.send(mav.MAVLink_param_set_message(self.sysid, hil.COMP_FCU, name.encode(), float(value),
                                                    mav.MAV_PARAM_TYPE_REAL32))
            m = self.wait_for(lambda m: m.get_type() == "PARAM_VALUE" and _text(m.param_id) == name, timeout / 3)
            if m is not None:
                self.wait_for(lambda m: m.get_type() == "STATUSTEXT", 0.1)
                refusal = next((s for s in self.statustexts[n0:] if name in s), None)
                return _value(m), refusal
        why = next((s for s in self.statustexts[n0:] if name in s), "no PARAM_VALUE")
        raise UserError(f"{name}: {why}" + self.signing_hint())

    def param_set_many(self, values: dict[str, float], timeout: float = 3.0, rounds: int = 3
                       ) -> dict[str, tuple[float, str | None]]:
        """PARAM_SET of every value, pipelined: send them all, collect the echoes, resend the ones not echoed (up to
        `rounds` rounds within timeout); per name, (the value in force as echoed, the refusal text if refused).

        UserError naming the first parameter still without an echo at the end.
        """
        import re
        n0 = len(self.statustexts)
        got: dict[str, float] = {}
        for _ in range(rounds):
            missing = [n for n in values if n not in got]
            if not missing:
                break
            for name in missing:
                self.send(mav.MAVLink_param_set_message(self.sysid, hil.COMP_FCU, name.encode(), float(values[name]),
                                                        mav.MAV_PARAM_TYPE_REAL32))
            end = time.monotonic() + timeout / rounds
            while len(got) < len(values) and time.monotonic() < end:
                for m in self.poll(min(0.05, max(0.0, end - time.monotonic()))):
                    if m.get_type() == "PARAM_VALUE" and (name := _text(m.param_id)) in values:
                        got[name] = _value(m)
        self.poll(0.05)                              # a refusal's STATUSTEXT comes with its echo: any straggler
        missing = [n for n in values if n not in got]
        if missing:
            why = next((s for s in self.statustexts[n0:] if missing[0] in s), "no PARAM_VALUE")
            raise UserError(f"{missing[0]}: {why}" + (f" (and {len(missing) - 1} more without an echo)"
                                                      if len(missing) > 1 else "") + self.signing_hint())
        said = self.statustexts[n0:]
        return {n: (got[n], next((s for s in said if re.search(rf"(?<![A-Z0-9_]){n}(?![A-Z0-9_])", s)), None))
                for n in values}

    def param_list(self, timeout: float = 3.0) -> list[tuple[int, str, float]]:
        """Every parameter (PARAM_REQUEST_LIST; missing indices re-read one by one)."""
        self.send(mav.MAVLink_param_request_list_message(self.sysid, hil.COMP_FCU))
        got: dict[int, tuple[str, float]] = {}
        count = None
        end = time.monotonic() + timeout
        while time.monotonic() < end and (count is None or len(got) < count):
            for m in self.poll(0.1):
                if m.get_type() == "PARAM_VALUE":
                    count = m.param_count
                    got[m.param_index] = (_text(m.param_id), _value(m))
            if count is not None and len(got) < count and time.monotonic() > end - timeout / 2:
                for i in set(range(count)) - set(got):
                    self.send(mav.MAVLink_param_request_read_message(self.sysid, hil.COMP_FCU, b"", i))
        if count is None or len(got) < count:
            raise UserError(f"parameter list incomplete: {len(got)} of {count}" + self.signing_hint())
        return [(i, *got[i]) for i in range(count)]


def _value(m: Message) -> float:
    """A PARAM_VALUE's value: REAL32 as it is, INT32 from its bytes (PX4's bytewise encoding, `fcu.ground.params`)."""
    v = decode(m.param_type, m.param_value)
    return float(m.param_value) if v is None else v


def route(host: str, port: int) -> tuple[str, str]:
    """(the host's IPv4 address, the local address the route to it leaves from) — what a client must bind.

    A UDP `connect` picks the source address of the route and sends nothing. Loopback hosts get a loopback source,
    a LAN host the address of the interface that reaches it; UserError if the host does not resolve or has no route.
    """
    try:
        remote = socket.getaddrinfo(host, port, socket.AF_INET, socket.SOCK_DGRAM)[0][4][0]
    except (socket.gaierror, UnicodeError) as exc:
        raise UserError(f"--host {host}: cannot resolve it to an IPv4 address ({exc})") from None
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.connect((remote, port))
        return str(remote), str(s.getsockname()[0])
    except OSError as exc:
        raise UserError(f"--host {host}: no route to {remote} from this machine ({exc.strerror})") from None
    finally:
        s.close()


def connect(args: argparse.Namespace) -> Vehicle:
    """A connection to the fcu the command line names (--host, --port or --instance, --timeout, --signing-key)."""
    port = API_PORT + args.instance if args.port is None else args.port
    return Vehicle(args.host, port, hil.system_id(args.instance), args.timeout, signing_key=signing_key(args))


def signing_key(args: argparse.Namespace) -> bytes | None:
    """The 32-byte key of `--signing-key FILE` / `--signing-passphrase TEXT`, None without; UserError if unusable."""
    try:
        return signing.key_of(getattr(args, "signing_key", None), getattr(args, "signing_passphrase", None))
    except ValueError as exc:
        raise UserError(str(exc)) from None


def add_signing_flag(p: argparse.ArgumentParser) -> None:
    """`--signing-key FILE` / `--signing-passphrase TEXT` on a command that talks to (or starts) an fcu."""
    signing.add_flags(p, "")


def _text(s: str | bytes) -> str:
    if isinstance(s, bytes):
        s = s.decode("ascii", "replace")
    return s.split("\x00", 1)[0]


def result_name(r: int) -> str:
    return RESULT_NAMES.get(r, str(r))


def quat_ned(roll_deg: float, pitch_deg: float, yaw_deg: float) -> list[float]:
    """MAVLink attitude quaternion (FRD -> NED) of roll, pitch, yaw in degrees (aerospace convention)."""
    return list(euler321.quat(math.radians(roll_deg), math.radians(pitch_deg), math.radians(yaw_deg)))
