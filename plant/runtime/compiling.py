"""What numba is compiling now (its on-disk cache cold or stale), said while it compiles, with the time it takes.

numba compiles a kernel at its first call unless its cache holds it; only a real compile raises the
"numba:compile" event (a load from the cache does not), so what is said here is exact: a warm cache says nothing.

In-process (`gcs run`, `gcs reproduce`): `announce(what)` prints on stderr, while a compile lasts, which kernel
and for how long. A child process (the plant, the fcu under `gcs demo`, `gcs sitl`, `gcs case`) given a status
file in $QUADARM_COMPILE_STATUS writes its compile state there (`child_setup`); the parent reads it (`read`) and
says it (`Progress`).
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TextIO

STATUS_ENV = "QUADARM_COMPILE_STATUS"      # a child writes its compile state to this file (JSON, `State`)
SIMULATE_ENV = "QUADARM_SIMULATE_COMPILE_S"  # tests: a child behaves as if its kernels took this long to compile
EVERY_S = 10.0                             # wall: how often a compile that goes on is said again
WHY = "a first run after an install or an update; later runs load them from the cache"


@dataclass
class State:
    """A process's compile state: what it compiles now (None: nothing), since when, how many kernels so far."""

    compiling: str | None = None
    since: float = 0.0                     # time.time() when the current compile started
    compiled: int = 0                      # top-level compiles started so far
    first: float | None = None             # time.time() of the first compile
    seconds: float = 0.0                   # wall spent compiling, finished compiles only


def name_of(dispatcher: object) -> str:
    """A compiled function's dotted name (`module.qualname`)."""
    f = getattr(dispatcher, "py_func", None)
    if f is None:
        return str(dispatcher)
    return f"{f.__module__}.{f.__qualname__}"


class Watch:
    """numba's compile events folded into a `State`: the outermost compile of a call (its callees compile inside it).

    on_change: called after each outermost start and end with the state (from the compiling thread).
    """

    def __init__(self, on_change: Callable[[State], None] | None = None,
                 clock: Callable[[], float] = time.time) -> None:
        self.state = State()
        self.on_change = on_change
        self.clock = clock
        self._depth = 0
        self._lock = threading.Lock()

    def started(self, name: str) -> None:
        with self._lock:
            self._depth += 1
            if self._depth > 1:
                return
            now = self.clock()
            s = self.state
            s.compiling, s.since, s.compiled = name, now, s.compiled + 1
            s.first = now if s.first is None else s.first
        self._changed()

    def ended(self) -> None:
        with self._lock:
            self._depth = max(0, self._depth - 1)
            if self._depth:
                return
            s = self.state
            s.seconds += self.clock() - s.since
            s.compiling = None
        self._changed()

    def _changed(self) -> None:
        if self.on_change is not None:
            self.on_change(State(**asdict(self.state)))

    def install(self) -> Callable[[], None]:
        """Listen to numba's compile events (imports numba); returns the function that stops listening."""
        from numba.core import event

        watch = self

        class _Listener(event.Listener):
            def on_start(self, ev: event.Event) -> None:
                watch.started(name_of((ev.data or {}).get("dispatcher")))

            def on_end(self, ev: event.Event) -> None:
                watch.ended()

        listener = _Listener()
        event.register("numba:compile", listener)
        return lambda: event.unregister("numba:compile", listener)


def write(path: str | Path, state: State) -> None:
    """Write a state file atomically (the parent may read it at any time)."""
    p = Path(path)
    tmp = p.with_name(p.name + f".{os.getpid()}.tmp")
    tmp.write_text(json.dumps(asdict(state)))
    os.replace(tmp, p)


def read(path: str | Path) -> State | None:
    """A child's state file (None: not written yet, or unreadable)."""
    try:
        return State(**json.loads(Path(path).read_text()))
    except (OSError, ValueError, TypeError):
        return None


def child_setup(prog: str) -> None:
    """In a child process, before its kernels are called: write its compile state to $QUADARM_COMPILE_STATUS.

    With $QUADARM_SIMULATE_COMPILE_S (tests) it first behaves as one compile of that many seconds, named
    `<prog> (simulated compile)`, without calling numba.
    """
    path = os.environ.get(STATUS_ENV)
    if not path:
        return

    def _write(s: State) -> None:
        with contextlib.suppress(OSError):
            write(path, s)

    w = Watch(_write)
    _write(w.state)
    sim = os.environ.get(SIMULATE_ENV)
    if sim:
        w.started(f"{prog} (simulated compile)")
        time.sleep(float(sim))
        w.ended()
    w.install()


def elapsed(seconds: float) -> str:
    """A wait's length for people: 42 s, 3 min 05 s."""
    s = int(seconds)
    return f"{s} s" if s < 60 else f"{s // 60} min {s % 60:02d} s"


class Progress:
    """Says what the processes are compiling, once when it starts, then every EVERY_S, and when it is done.

    what: the command ("gcs demo"). update() takes each process's state (None: not known yet); said on `out`.
    """

    def __init__(self, what: str, out: TextIO | None = None, clock: Callable[[], float] = time.monotonic,
                 every_s: float = EVERY_S, quiet: bool = False) -> None:
        self.what = what
        self.out = out
        self.clock = clock
        self.every_s = every_s
        self.quiet = quiet
        self.t0: float | None = None           # when a compile was first seen
        self.next_say = 0.0
        self.said_names: set[str] = set()
        self.compiling: dict[str, str] = {}
        self._lock = threading.Lock()            # update() is called from a ticker and from the compiling thread

    def _say(self, text: str) -> None:
        if not self.quiet:
            print(f"{self.what}: {text}", file=self.out or sys.stderr, flush=True)

    @property
    def active(self) -> bool:
        """Something is compiling now."""
        return bool(self.compiling)

    def update(self, states: dict[str, State | None]) -> None:
        with self._lock:
            self._update(states)

    def _update(self, states: dict[str, State | None]) -> None:
        now = self.clock()
        self.compiling = {who: s.compiling for who, s in states.items() if s is not None and s.compiling}
        if not self.compiling:
            return
        new = set(self.compiling.values()) - self.said_names
        if self.t0 is None:
            self.t0 = now
            self._say(f"compiling the kernels ({WHY}): {self._now()}")
        elif new or now >= self.next_say:
            self._say(f"still compiling, {elapsed(now - self.t0)} so far: {self._now()}")
        else:
            return
        self.said_names |= set(self.compiling.values())
        self.next_say = now + self.every_s

    def _now(self) -> str:
        return "; ".join(f"{who} {name}" if who else name for who, name in self.compiling.items())

    def done(self) -> None:
        """The wait is over: say how long compiling took (nothing if nothing compiled)."""
        with self._lock:
            self._done()

    def _done(self) -> None:
        if self.t0 is not None:
            self._say(f"kernels compiled in {elapsed(self.clock() - self.t0)}; they load from the cache next time")
            self.t0 = None
        self.compiling = {}


@contextlib.contextmanager
def announce(what: str, out: TextIO | None = None, poll_s: float = 1.0) -> Iterator[Progress]:
    """In-process: while the block runs, say what numba compiles when it starts, every EVERY_S while it goes on
    (checked each poll_s), and how long it took."""
    progress = Progress(what, out)
    watch = Watch(lambda s: progress.update({"": s}))
    stop_listening = watch.install()
    done = threading.Event()

    def _tick() -> None:
        while not done.wait(poll_s):
            progress.update({"": watch.state})

    t = threading.Thread(target=_tick, name="compile-progress", daemon=True)
    t.start()
    try:
        yield progress
    finally:
        done.set()
        t.join(2 * poll_s)
        stop_listening()
        progress.done()


@contextlib.contextmanager
def waiting(what: str, doing: str, out: TextIO | None = None, every_s: float = EVERY_S) -> Iterator[None]:
    """Say `doing` with the elapsed time while a slow block runs (first after 1 s, then every every_s)."""
    t0 = time.monotonic()
    done = threading.Event()

    def _tick() -> None:
        wait = 1.0
        while not done.wait(wait):
            print(f"{what}: {doing} ({elapsed(time.monotonic() - t0)})", file=out or sys.stderr, flush=True)
            wait = every_s

    t = threading.Thread(target=_tick, name="wait-progress", daemon=True)
    t.start()
    try:
        yield
    finally:
        done.set()
        t.join(1.0)


FONTS = "matplotlib is building its font cache (once; later runs reuse it)"


def font_cache_cold(cachedir: str | Path | None = None) -> bool:
    """Whether matplotlib has no font cache yet (its first import of a figure then builds one: seconds to
    minutes). cachedir: matplotlib's (default `matplotlib.get_cachedir()`)."""
    if cachedir is None:
        import matplotlib
        cachedir = matplotlib.get_cachedir()
    return not any(Path(cachedir).glob("fontlist-v*.json"))


@contextlib.contextmanager
def fonts(what: str, out: TextIO | None = None, cachedir: str | Path | None = None) -> Iterator[None]:
    """Around the first import of matplotlib's figures: said with the time while its font cache is built."""
    if not font_cache_cold(cachedir):
        yield
        return
    with waiting(what, FONTS, out):
        yield
