"""Generators of random walks: ``[random] scenario = {generator = "NAME"}`` draws a whole walk
(the ``scenario`` factor, :mod:`.factors`) per draw from the study's seeded numpy Generator.

- ``random_walks``: the robustness sweep's walks (docs/robustness.md, formerly drawn inside
  ``benchmarks/sweep_random.py``; the same seed gives the same walks): 10-14 s; 1-4 velocity
  segments inside and beyond ``v_max`` (reversals, stops, one axis); 0-3 pushes of 20-150 N for
  0.1-0.5 s; draws j with j % 3 == 2 also get random parameters (T 2-4 s, β 0.75-0.9,
  zmp_margin 0-3 cm, stance 0.65-1.1 × 0.35-0.65 m, α 0.35-0.65, partition and support), which
  the planner may refuse (a row of exit class ``refused``).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

#: Params.v_max default (m/s), to draw references inside and beyond it.
V_MAX = (0.2, 0.12)


def _velocity(rng: np.random.Generator, prev: list[float] | None) -> list[float]:
    kind = rng.choice(
        ["inside", "beyond", "reverse", "stop", "axis"], p=[0.4, 0.2, 0.15, 0.1, 0.15]
    )
    if kind == "reverse" and prev is not None:
        return [-prev[0], -prev[1]]
    if kind == "stop":
        return [0.0, 0.0]
    scale = rng.uniform(1.0, 4.0) if kind == "beyond" else 1.0
    v = [rng.uniform(-1, 1) * V_MAX[0] * scale, rng.uniform(-1, 1) * V_MAX[1] * scale]
    if kind == "axis":
        v[int(rng.integers(2))] = 0.0
    return [round(x, 4) for x in v]


def _params(rng: np.random.Generator) -> dict:
    partition = str(rng.choice(["front-back", "left-right", "adaptive"]))
    return {
        "T": round(rng.uniform(2.0, 4.0), 3),
        "beta": round(rng.uniform(0.75, 0.9), 3),
        "zmp_margin": round(rng.uniform(0.0, 0.03), 4),
        "stance_length": round(rng.uniform(0.65, 1.1), 3),
        "stance_width": round(rng.uniform(0.35, 0.65), 3),
        "alpha": 0.5 if partition == "adaptive" else round(rng.uniform(0.35, 0.65), 3),
        "partition": partition,
        "support": str(rng.choice(["hybrid", "point", "report"])),
    }


def draw_scenario(rng: np.random.Generator, random_params: bool) -> dict:
    """One walk as a dict of the scenario-file layout (duration, segment, push, params)."""
    duration = round(rng.uniform(10.0, 14.0), 2)
    n_seg = int(rng.integers(1, 5))
    starts = [0.0] + sorted(round(x, 2) for x in rng.uniform(1.0, duration - 1.0, n_seg - 1))
    starts = [s for i, s in enumerate(starts) if i == 0 or s > starts[i - 1]]
    segs, prev = [], None
    for s in starts:
        prev = _velocity(rng, prev)
        segs.append({"start": float(s), "v": prev})
    pushes = []
    for _ in range(int(rng.integers(0, 4))):
        f, ang = rng.uniform(20.0, 150.0), rng.uniform(0, 2 * math.pi)
        pushes.append(
            {
                "start": round(rng.uniform(0.5, duration - 1.0), 2),
                "duration": round(rng.uniform(0.1, 0.5), 2),
                "force": [round(f * math.cos(ang), 1), round(f * math.sin(ang), 1)],
            }
        )
    out = {"duration": duration, "segment": segs, "push": pushes}
    if random_params:
        out["params"] = _params(rng)
    return out


def random_walks(rng: np.random.Generator, j: int) -> dict:
    """Draw j of the ``random_walks`` generator (see the module docstring)."""
    return draw_scenario(rng, random_params=(j % 3 == 2))


GENERATORS: dict[str, Callable[[np.random.Generator, int], dict]] = {"random_walks": random_walks}
