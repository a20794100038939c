"""A lean MAVLink 2 UDP endpoint: one socket read per datagram, one parse of it, the caller dispatches."""

from __future__ import annotations

import errno
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from plant.hil import codec as hilcodec
from plant.hil.codec import mav_link

Address = tuple[str, int]
MAX_DATAGRAM = 65535
SPIN_PAUSE_S = 5e-6            # between two polls of a spinning receive (perf_counter is not a syscall)


def _accepted(m: Any) -> bool:
    """A decoded frame we take: MAVLink 2 (the contract: a MAVLink 1 frame is refused) of a known message id."""
    kind = m.get_type()
    return kind != "BAD_DATA" and not kind.startswith("UNKNOWN") and m.get_msgbuf()[:1] == b"\xfd"


class PortInUse(OSError):
    """The UDP port a process must bind is taken (the message names it)."""


@dataclass
class LinkCounters:
    """What a link has seen: datagrams, frames, and frames it could not parse."""

    datagrams_in: int = 0
    frames_in: int = 0
    bad_frames: int = 0
    datagrams_out: int = 0
    v1_frames: int = 0           # MAVLink 1 frames (refused: the links speak MAVLink 2 only), among bad_frames


class Link:
    """One UDP socket bound to `bind` (port 0: any free port) with its own MAVLink 2 encoder/parser.

    `recv(timeout)` does one socket read and returns the frames of that datagram with the sender's address;
    `send(data, addr)` sends bytes. Nothing here knows any message type: the caller dispatches on get_type().
    lean: parse with `plant.hil.codec` (the lockstep link: its four messages decode without pymavlink's per-byte
    parser; anything else still goes through pymavlink's decode) instead of pymavlink's `parse_buffer`.
    tap: when set, called with every raw datagram received (before parsing) and sent (before `sendto`), e.g. a
    `fcu.process.tlog.TlogWriter.write`; None (the default) costs one attribute test per datagram.
    """

    def __init__(self, bind: Address, system: int, component: int, what: str = "link", lean: bool = False) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind(bind)
        except OSError as exc:
            self.sock.close()
            if exc.errno == errno.EADDRINUSE:
                raise PortInUse(f"udp {bind[0]}:{bind[1]} ({what}) is already in use by another process: "
                                f"stop it, or pick another port (or --instance N)") from None
            raise PortInUse(f"cannot bind udp {bind[0]}:{bind[1]} ({what}): {exc.strerror}") from None
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)   # 4 MiB: a burst of ground traffic waits
        self.address: Address = self.sock.getsockname()
        self.mav = mav_link(system, component)
        self.counters = LinkCounters()
        self.lean = lean
        self.tap: Callable[[bytes], object] | None = None
        self._timeout: float | None = -1.0
        self.v1_in_last = 0          # MAVLink 1 frames in the last datagram received (its sender: recv's address)

    def _read(self, timeout: float | None) -> tuple[bytes, Address] | None:
        if timeout != self._timeout:
            self.sock.settimeout(timeout)
            self._timeout = timeout
        try:
            return self.sock.recvfrom(MAX_DATAGRAM)
        except (TimeoutError, BlockingIOError):
            return None
        except ConnectionRefusedError:        # an ICMP error from an earlier send to a closed port
            return None

    def recv(self, timeout: float | None, spin: float = 0.0) -> tuple[list, Address | None]:
        """The frames of the next datagram and its sender, or ([], None) on timeout (seconds; 0 polls).

        spin: first poll without sleeping for up to this long (s). A sleeping receiver costs ~150 us of wake-up
        per datagram on a small VM; a peer that answers within the window is read at once.
        """
        got = None
        if spin > 0.0:
            end = time.perf_counter() + min(spin, timeout if timeout is not None else spin)
            while got is None:
                got = self._read(0.0)
                if got is None:
                    now = time.perf_counter()
                    if now >= end:
                        break
                    pause = now + SPIN_PAUSE_S        # poll the socket every few µs, not in a syscall storm
                    while time.perf_counter() < pause:
                        pass
            if got is None and timeout is not None:
                timeout = max(0.0, timeout - spin)
        if got is None:
            got = self._read(timeout)
            if got is None:
                return [], None
        data, addr = got
        if self.tap is not None:
            self.tap(data)
        self.counters.datagrams_in += 1
        self.v1_in_last = 0
        good, bad = self._parse_lean(data) if self.lean else self._parse(data)
        if not self.v1_in_last and data[:1] == b"\xfe" and not good:   # one the parser refused whole (signing)
            self.v1_in_last = 1
            self.counters.v1_frames += 1
        self.counters.bad_frames += bad
        self.counters.frames_in += len(good)
        return good, addr

    def _parse_lean(self, data: bytes) -> tuple[list, int]:
        """The frames of one datagram by `plant.hil.codec` (anything not lockstep still through pymavlink)."""
        good, bad = hilcodec.parse(self.mav, data)
        if any(type(m) is not hilcodec.Fast for m in good):
            n = len(good)
            self._count_v1([m for m in good if type(m) is not hilcodec.Fast])
            good = [m for m in good if type(m) is hilcodec.Fast or _accepted(m)]
            bad += n - len(good)
        return good, bad

    def _count_v1(self, msgs: list) -> None:
        v1 = sum(1 for m in msgs if m.get_type() != "BAD_DATA" and m.get_msgbuf()[:1] == b"\xfe")
        self.v1_in_last += v1
        self.counters.v1_frames += v1

    def _parse(self, data: bytes) -> tuple[list, int]:
        """The accepted frames of one datagram by pymavlink, and how many frames it could not take."""
        mav = self.mav
        bad = 0
        try:
            msgs = mav.parse_buffer(data) or []
        except Exception:                     # pymavlink raises MAVError (or worse) on some garbage
            msgs = []
            bad += 1
        if mav.buf_len() > 0:           # a truncated frame: a datagram holds whole frames, drop the rest
            mav.buf, mav.buf_index, mav.expected_length = bytearray(), 0, 8
            bad += 1
        self._count_v1(msgs)
        good = [m for m in msgs if _accepted(m)]
        return good, bad + len(msgs) - len(good)

    def send(self, data: bytes, addr: Address | None) -> None:
        """Send one datagram to addr (None: no peer yet, nothing is sent); a peer that went away (ICMP port
        unreachable) is not an error."""
        if addr is None:
            return
        if self.tap is not None:
            self.tap(data)
        try:
            self.sock.sendto(data, addr)
            self.counters.datagrams_out += 1
        except (ConnectionRefusedError, BlockingIOError):
            pass

    def close(self) -> None:
        """Close the socket."""
        self.sock.close()
