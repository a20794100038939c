"""Fly a quadarm vehicle with MAVSDK-Python 4.x: discover it, read and set parameters, hold an OFFBOARD attitude.

Start a vehicle first (`gcs sitl`), then run `python docs/examples/mavsdk_attitude.py`. MAVSDK 4.x makes a System
through `Mavsdk`: the 1.x/2.x pattern `System(); await drone.connect(...)` fails with "System is not constructed
directly". Prints what it sees, one line a step; exits 1 with one line if something fails.
"""

from __future__ import annotations

import argparse
import asyncio
import sys

#: Where MAVSDK listens: the fcu sends its API stream to 127.0.0.1:14540 (14540 + N for `gcs sitl --instance N`).
DEFAULT_CONNECTION = "udpin://127.0.0.1:14540"


async def fly(connection: str, roll_deg: float, pitch_deg: float, thrust: float, hold_s: float) -> None:
    """Discover the vehicle on connection, then: attitude, parameters, OFFBOARD attitude for hold_s, Hold."""
    from mavsdk import ComponentType
    from mavsdk.asyncio import Configuration, Mavsdk
    from mavsdk.asyncio.plugins.offboard import Attitude, OffboardAsync
    from mavsdk.asyncio.plugins.param import ParamAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as sdk:
        await sdk.add_any_connection(connection)
        system = await sdk.first_autopilot(timeout_s=30.0)
        if system is None:
            raise RuntimeError(f"no vehicle on {connection} within 30 s: start one with `gcs sitl`")
        tel, param, off = TelemetryAsync(system), ParamAsync(system), OffboardAsync(system)
        print(f"connected: system {await system.get_system_id()}", flush=True)

        async for e in tel.subscribe_attitude_euler():          # one attitude sample
            print(f"attitude: roll {e.roll_deg:.2f} pitch {e.pitch_deg:.2f} yaw {e.yaw_deg:.2f} deg", flush=True)
            break

        # parameters: floats (REAL32) and integers (INT32: switches, modes, the seed), as PX4 serves them
        eps = await param.get_param_float("SMC_EPS")
        mode = await param.get_param_int("CTL_MODE")
        print(f"parameters: SMC_EPS = {eps:g}, CTL_MODE = {mode} (0 the thesis' law, 1 the robust one)", flush=True)
        await param.set_param_float("COM_OF_LOSS_T", 1.0)      # OFFBOARD falls back after 1 s without setpoints

        # OFFBOARD as PX4: a setpoint first, then start; MAVSDK keeps sending it at 20 Hz. MAVSDK's attitude
        # setpoint always carries a thrust: hover is a fraction of about 0.34.
        await off.set_attitude(Attitude(roll_deg, pitch_deg, 0.0, thrust))
        await off.start()
        print(f"offboard: holding roll {roll_deg:g} pitch {pitch_deg:g} deg, thrust {thrust:g}", flush=True)
        await asyncio.sleep(hold_s)
        async for e in tel.subscribe_attitude_euler():
            print(f"attitude: roll {e.roll_deg:.2f} pitch {e.pitch_deg:.2f} yaw {e.yaw_deg:.2f} deg", flush=True)
            break
        await off.stop()                                       # Hold: the vehicle levels and holds altitude
        print("offboard: stopped (Hold)", flush=True)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--connect", default=DEFAULT_CONNECTION, help=f"MAVSDK connection (default {DEFAULT_CONNECTION})")
    p.add_argument("--roll", type=float, default=6.0, help="roll to hold, deg (default 6)")
    p.add_argument("--pitch", type=float, default=-4.0, help="pitch to hold, deg (default -4)")
    p.add_argument("--thrust", type=float, default=0.34, help="thrust fraction (default 0.34, about hover)")
    p.add_argument("--seconds", type=float, default=4.0, help="how long to hold it (default 4)")
    a = p.parse_args(argv)
    try:
        asyncio.run(asyncio.wait_for(fly(a.connect, a.roll, a.pitch, a.thrust, a.seconds), 120.0))
    except Exception as exc:                                   # one line, no traceback
        print(f"mavsdk_attitude: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
