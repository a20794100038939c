"""With real sensors too: the robust law stays better than the baseline with the plant's default sensor
errors on what the fcu reads (plant realism: noise on, drag and wind off), scored on the true attitude."""

from __future__ import annotations

import pytest

from gcs import sim
from plant.realism.config import Realism

NOISE_ONLY = Realism(enabled=True, drag=False, wind=False)


@pytest.mark.parametrize("name", ["4", "5", "payload", "stress-payload0", "demo"])
def test_robust_beats_the_baseline_with_sensor_noise(name) -> None:
    rms = {}
    for c in ("baseline", "robust"):
        r = sim.run(name, c, realism=NOISE_ONLY, realism_seed=0)
        m = r.metrics()
        assert not m["lost"], (name, c, m["lost_why"])
        assert r.realism["noise"]                    # the noise was on, in what the fcu read
        rms[c] = m["rms_deg"]
    assert rms["robust"] < rms["baseline"], rms
