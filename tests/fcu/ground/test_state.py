"""The vehicle's ground-side state has one owner: only `fcu.ground.state` assigns its fields."""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

from fcu.ground import state
from fcu.ground.state import VehicleState

GROUND = Path(state.__file__).resolve().parent
#: Set by the process shell (the link's status), which no module of fcu/ground writes.
SHELL_FIELDS = {"hil_up", "hil_lost", "in_flight", "bad_packets", "scenario_running"}


def test_only_the_state_module_assigns_the_state() -> None:
    fields = {f.name for f in dataclasses.fields(VehicleState)}
    offenders = []
    for path in sorted(GROUND.glob("*.py")):
        if path.name == "state.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            targets = (node.targets if isinstance(node, ast.Assign)
                       else [node.target] if isinstance(node, (ast.AugAssign, ast.AnnAssign)) else [])
            for t in targets:
                for el in (t.elts if isinstance(t, ast.Tuple) else [t]):
                    if isinstance(el, ast.Attribute) and el.attr in fields:
                        offenders.append(f"{path.name}:{el.lineno} {el.attr}")
    assert not offenders, offenders


def test_a_cut_terminates_and_arming_ends_it() -> None:
    g = VehicleState()
    g.terminate()
    assert (g.armed, g.terminated) == (False, True)
    g.arm()
    assert (g.armed, g.terminated) == (True, False)
    assert SHELL_FIELDS <= {f.name for f in dataclasses.fields(VehicleState)}
