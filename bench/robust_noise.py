"""The robust law against the baseline with the plant's default sensor noise: does it stay better with real sensors?

Run: `python bench/robust_noise.py [--seeds 0,1,2]`. Flies cases 4 and 5, payload, stress-payload0 and the demo
profile in-process with `plant.realism.config.Realism(enabled=True, drag=False, wind=False)` (plant realism's
default sensor errors on what the fcu reads; the score is on the true attitude) and prints each flight's RMS with
both controllers, per seed, and whether robust is better in every one.
"""

from __future__ import annotations

import argparse

from plant.runtime import cache  # noqa: E402

cache.setup()

from gcs import sim  # noqa: E402
from plant.realism.config import Realism  # noqa: E402

FLIGHTS = ("4", "5", "payload", "stress-payload0", "demo")
NOISE_ONLY = Realism(enabled=True, drag=False, wind=False)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0,1,2", help="realism seeds (comma-separated; default 0,1,2)")
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    ok = True
    print(f"{'flight':>16s} {'seed':>4s} {'baseline':>9s} {'robust':>9s}  better")
    for name in FLIGHTS:
        for seed in seeds:
            rms = {}
            held = {}
            for c in ("baseline", "robust"):
                m = sim.run(name, c, realism=NOISE_ONLY, realism_seed=seed).metrics()
                rms[c], held[c] = float(m["rms_deg"]), not m["lost"]
            better = held["robust"] and (rms["robust"] < rms["baseline"] or not held["baseline"])
            ok &= better
            print(f"{name:>16s} {seed:4d} {rms['baseline']:9.4f} {rms['robust']:9.4f}  {'yes' if better else 'NO'}")
    print(f"goal 5 (noise): robust better than the baseline in every flight and seed: {'MET' if ok else 'NOT MET'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
