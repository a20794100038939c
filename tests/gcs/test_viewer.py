"""The viewer: the blueprint's panels, parts of one run merged, a part per child, the web viewer on loopback only."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from rrdread import read_rows

from fcu.record import ControlLogger, control_series
from gcs import viewer
from gcs.telemetry import telemetry_series
from plant.dynamics import DT_US
from plant.runtime import recording as rrlog
from plant.runtime import rrnames as rn
from plant.sim.record import TruthLogger, truth_series

RERUN = str(Path(sys.executable).with_name("rerun"))


def test_every_panel_has_data_and_the_3d_view_names_its_frame() -> None:
    logged = [s.path for s in truth_series(realism=True) + control_series()]
    logged += [s.path for ss in telemetry_series().values() for s in ss]
    for origin, title in viewer.panels():
        assert any(p.startswith(origin + "/") for p in logged), (origin, title)
    assert "NED" in viewer.VIEW_3D_NAME
    viewer.blueprint()                       # builds


def test_parts_of_one_run_merge_into_one_file(tmp_path: Path, model, procs) -> None:
    # GIVEN two processes' parts of one run (same recording id), e.g. plant truth and fcu control
    args = argparse.Namespace(viewer=False, web=False, rrd=str(tmp_path / "run.rrd"), connect=None,
                              recording_id="run-1", web_port=0)
    s = viewer.start(args)
    plant_part = s.recorder("plant")
    fcu_part = s.recorder("fcu")
    tl, cl = plant_part.attach(TruthLogger, model), fcu_part.attach(ControlLogger, 2)
    from plant.state import initial_state
    x = initial_state(model)
    z3, z2 = np.zeros(3), np.zeros(2)
    for k in range(100):
        tl.log_step(k * DT_US, x)
        cl.log_step(k * DT_US, z3, z3, z2, z2, np.zeros(4), z3, z3, z3, 0.1)
    plant_part.close()
    fcu_part.close()
    # WHEN the run ends
    out = s.merge_parts()
    # THEN one verified file with both processes' rows under one recording, and no parts left behind
    assert out == tmp_path / "run.rrd" and sorted(p.name for p in tmp_path.iterdir()) == ["run.rrd"]
    rows, _, recs = read_rows(out)
    assert {r.recording_id for r in recs} == {"run-1"}
    assert rows[rn.euler_path("roll", rn.TRUE)].t_ns.size == 100
    assert rows[rn.euler_path("roll", rn.CMD)].t_ns.size == 100
    res = procs.run([RERUN, "rrd", "verify", str(out)])
    assert res.returncode == 0, res.stdout + res.stderr


def test_child_args_pass_the_recording_id_and_a_part_file(tmp_path: Path) -> None:
    s = viewer.ViewerSession("run-2", rrd=tmp_path / "d.rrd", connect="rerun+http://127.0.0.1:9/proxy")
    assert s.child_args("plant") == ["--recording-id", "run-2", "--connect", "rerun+http://127.0.0.1:9/proxy",
                                     "--rrd", str(tmp_path / "d.plant.rrd"), "--rrd-no-footer"]
    assert s.child_env()[rrlog.RECORDING_ID_ENV] == "run-2"


def _listening(port: int) -> list[str]:
    """Local addresses (hex, as /proc/net/tcp*) listening on port."""
    out = []
    for f in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(f).read_text().splitlines()[1:]
        except OSError:
            continue
        for ln in lines:
            local, _, state = ln.split()[1], ln.split()[2], ln.split()[3]
            addr, p = local.split(":")
            if int(p, 16) == port and state == "0A":
                out.append(addr)
    return out


def test_web_viewer_serves_on_loopback_only(procs) -> None:
    # GIVEN `--web`
    args = argparse.Namespace(viewer=False, web=True, rrd=None, connect=None, recording_id="web-1", web_port=0)
    s = viewer.start(args)
    procs.adopt(*s.procs, group=True)          # the rerun server and its viewer: stopped with their group
    # THEN both the gRPC server and the web viewer listen on 127.0.0.1 only
    grpc_port = int(s.connect.rsplit(":", 1)[1].split("/")[0])
    web_port = int(s.web_url.split(":")[2].split("/")[0])
    for port in (grpc_port, web_port):
        assert viewer.wait_port(port)
        addrs = _listening(port)
        assert addrs and all(a == "0100007F" for a in addrs), (port, addrs)
