"""A real third-party client: MAVSDK-Python 4.x discovers the vehicle, reads telemetry, params, flies offboard."""

from __future__ import annotations

import asyncio
import time

import pytest

mavsdk = pytest.importorskip("mavsdk")


@pytest.fixture(scope="module")
def pair(module_procs):
    p = module_procs.pair(plant_args=["--speed", "1", "--status-s", "0"], fcu_args=["--status-s", "0"])
    yield p
    assert p.stop() == {"fcu": 0, "plant": 0}


async def _session(api_remote: int) -> dict:
    from mavsdk import ComponentType
    from mavsdk.asyncio import Configuration, Mavsdk
    from mavsdk.asyncio.plugins.offboard import Attitude, OffboardAsync
    from mavsdk.asyncio.plugins.param import ParamAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    out: dict = {}
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as sdk:
        await sdk.add_any_connection(f"udpin://127.0.0.1:{api_remote}")
        system = await sdk.first_autopilot(timeout_s=20.0)
        assert system is not None, "MAVSDK did not discover the vehicle"
        tel, param, off = TelemetryAsync(system), ParamAsync(system), OffboardAsync(system)
        n, t0 = 0, time.monotonic()
        async for _e in tel.subscribe_attitude_euler():
            n += 1
            if time.monotonic() - t0 > 2.0:
                break
        out["euler_hz"] = n / (time.monotonic() - t0)
        out["eps"] = await param.get_param_float("SMC_EPS")
        await param.set_param_float("COM_OF_LOSS_T", 2.0)
        out["loss_t"] = await param.get_param_float("COM_OF_LOSS_T")
        await param.set_param_float("COM_OF_LOSS_T", 1.0)
        out["ctl_mode"] = await param.get_param_int("CTL_MODE")           # INT32, as PX4 serves it
        await param.set_param_int("NN_SEED", 7)
        out["seed"] = await param.get_param_int("NN_SEED")
        await param.set_param_int("NN_SEED", 0)
        every = await param.get_all_params()                               # the whole list, one request
        out["ints"] = {p.name: p.value for p in every.int_params}
        out["floats"] = {p.name: p.value for p in every.float_params}
        await off.set_attitude(Attitude(6.0, -4.0, 0.0, 0.34))
        await off.start()
        await asyncio.sleep(4.0)
        async for e in tel.subscribe_attitude_euler():
            out["att"] = (e.roll_deg, e.pitch_deg, e.yaw_deg)
            break
        async for fm in tel.subscribe_flight_mode():
            out["mode"] = str(fm)
            break
        await off.stop()
    return out


def test_mavsdk_discovers_reads_sets_and_flies_offboard(pair):
    from mavsdk import logging as mlog

    from fcu.ground.params import ParamStore
    said: list[str] = []
    mlog.log_subscribe(lambda level, text, file, line: said.append(text) or False)
    # GIVEN a vehicle at speed 1 WHEN MAVSDK attaches on the API remote port
    try:
        r = asyncio.run(asyncio.wait_for(_session(pair.ports.api_remote), 120.0))
    finally:
        mlog.log_unsubscribe()
    # THEN integer parameters read and set as ints, and the whole list arrives in its first burst
    store = ParamStore()
    assert r["ctl_mode"] == 0 and r["seed"] == 7, r
    assert set(r["ints"]) == {p.name for p in store.defs if p.integer} and r["ints"]["SAF_EN"] == 1
    assert len(r["ints"]) + len(r["floats"]) == len(store) and abs(r["floats"]["SMC_EPS"] - 0.05) < 1e-7
    assert not [t for t in said if "missed" in t], said
    # THEN attitude_euler at >= 20 Hz, float params read and set, offboard set_attitude tracked within 1.5 deg
    assert r["euler_hz"] >= 20.0, r
    assert abs(r["eps"] - 0.05) < 1e-7 and r["loss_t"] == 2.0
    roll, pitch, _ = r["att"]
    assert abs(roll - 6.0) <= 1.5 and abs(pitch + 4.0) <= 1.5, r
    assert "OFFBOARD" in r["mode"] or r["mode"] == "7", r      # FlightMode.OFFBOARD is 7 in MAVSDK 4.1
