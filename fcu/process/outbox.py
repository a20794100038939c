"""The fcu's ground links: a bound port with its peers, and the outbox that packs stream frames between HIL polls."""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

from plant.hil import messages as hilmsg
from plant.runtime.link import Address, Link

OUTBOX_MAX = 32                  # stream batches that wait for idle polls before they are sent at once
#: The largest datagram the fcu sends: an Ethernet MTU less the IPv4 and UDP headers. A receiver may read less
#: than 64 KiB per datagram (MAVSDK reads 2048 bytes and drops the rest: 40 of 95 PARAM_VALUEs of a one-datagram
#: parameter list), so a longer answer (the parameter list) leaves as several datagrams, frames never split.
MAX_DATAGRAM = 1500 - 20 - 8


def datagrams(frames: list[bytes]) -> list[bytes]:
    """Frames joined into datagrams of at most MAX_DATAGRAM bytes each (a longer frame alone), in order."""
    out: list[bytes] = []
    cur = b""
    for f in frames:
        if cur and len(cur) + len(f) > MAX_DATAGRAM:
            out.append(cur)
            cur = b""
        cur += f
    return out + [cur] if cur else out


class Outbox:
    """Stream batches waiting to be packed, one message per idle poll of the HIL socket, for every link at once.

    A batch is one message list for several ground links (each with its peers). `work` packs the batch's next
    message for each of its links (each link's own sequence numbers and signing) and, after the last one, sends
    the batch as one datagram per peer on every link together: the fcu calls it between polls of the HIL
    socket, so a burst of stream frames never holds up the plant's next step, and the copies of a message on
    the two links leave together (a .tlog writes it once). At most OUTBOX_MAX batches wait; a link's immediate
    `send` drains the outbox first, so each link's frames leave in the order they were packed.
    """

    def __init__(self, on_error: Callable[[str, Exception], None] | None = None) -> None:
        self._q: deque[tuple[list, list[tuple[GroundLink, list[Address]]]]] = deque()
        self._packed: list[list[bytes]] = []       # per destination link: frames of the first batch packed so far
        self.on_error = on_error                   # a message that fails to pack is dropped and reported here

    @property
    def pending(self) -> bool:
        return bool(self._q)

    def __len__(self) -> int:
        return len(self._q)

    def put(self, msgs: list, dests: list[tuple[GroundLink, list[Address]]]) -> None:
        """Leave msgs for `work` to pack and send to each (link, peers) of dests with any peers."""
        dests = [(gl, addrs) for gl, addrs in dests if addrs]
        if msgs and dests:
            if len(self._q) >= OUTBOX_MAX:            # streams faster than the idle polls pack them: catch up
                self.drain()
            self._q.append((msgs, dests))

    def work(self) -> None:
        """Pack the first batch's next message for each of its links; send the batch when that was its last."""
        msgs, dests = self._q[0]
        if not self._packed:
            self._packed = [[] for _ in dests]
        j = len(self._packed[0])
        for (gl, _), frames in zip(dests, self._packed, strict=True):
            try:
                frames.append(hilmsg.pack(gl.link.mav, msgs[j]))
            except Exception as exc:               # never raised out of the loop: dropped, counted, said once
                frames.append(b"")
                if self.on_error is not None:
                    self.on_error(f"packing {msgs[j].get_type()}", exc)
        if j + 1 == len(msgs):
            self._q.popleft()
            packed, self._packed = self._packed, []
            for (gl, addrs), frames in zip(dests, packed, strict=True):
                for data in datagrams([f for f in frames if f]):
                    for a in addrs:
                        gl.link.send(data, a)

    def drain(self) -> None:
        """Pack and send everything waiting."""
        while self._q:
            self.work()


class GroundLink:
    """A bound ground port: its default remote, and every peer heard within GND_PEER_T.

    `send` packs and sends now, after whatever the shared `outbox` holds (so frames leave in packing order).
    """

    def __init__(self, link: Link, remote: Address | None, name: str, outbox: Outbox | None = None) -> None:
        self.link, self.remote, self.name = link, remote, name
        self.outbox = outbox
        self.peers: dict[Address, float] = {}

    def prune(self, now: float, peer_t: float) -> None:
        """Forget peers silent for longer than peer_t."""
        self.peers = {a: seen for a, seen in self.peers.items() if now - seen <= peer_t}

    def targets(self, now: float, peer_t: float) -> list[Address]:
        t = [a for a, seen in self.peers.items() if now - seen <= peer_t]
        if self.remote is not None and self.remote not in t:
            t.append(self.remote)
        return t

    def pack(self, msgs: list) -> list[bytes]:
        """msgs packed with this link's sequence numbers (and signing), after what the outbox holds: datagrams of
        at most MAX_DATAGRAM bytes (one for a short answer)."""
        if self.outbox is not None and self.outbox.pending:
            self.outbox.drain()
        return datagrams([hilmsg.pack(self.link.mav, m) for m in msgs])

    def transmit(self, data: list[bytes], addrs: list[Address]) -> None:
        """The datagrams, in order, to each of addrs."""
        for a in addrs:
            for d in data:
                self.link.send(d, a)

    def send(self, msgs: list, addrs: list[Address]) -> None:
        """Pack msgs and send them (one datagram, or several for a long answer) to each of addrs, now (after what
        the outbox holds)."""
        if msgs and addrs:
            self.transmit(self.pack(msgs), addrs)
