"""sim.npz / sim_summary.json (centauro_gait.runs.sim): round trip and refusals naming the file.

Kept beside the physics tests because the physics check is the only writer; it belongs with
the other format tests of tests/runs.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from centauro_gait.exceptions import RunFileError
from centauro_gait.runs import sim as simfile


def _sim(n: int = 5, planned: bool = True) -> simfile.SimFile:
    rng = np.random.default_rng(1)
    return simfile.SimFile(
        t=np.arange(n) * 1e-3,
        base_pos=rng.normal(size=(n, 3)),
        base_quat=rng.normal(size=(n, 4)),
        com=rng.normal(size=(n, 3)),
        contact_forces=rng.normal(size=(n, 4, 3)),
        contact=rng.random((n, 4)) > 0.5,
        q=rng.normal(size=(n, 46)),
        contact_pos=np.full((n, 4, 3), np.nan),
        wheel_pos=rng.normal(size=(n, 4, 3)),
        tau=rng.normal(size=(n, 39)),
        cop=rng.normal(size=(n, 2)),
        com_ref=rng.normal(size=(n, 3)),
        slide_vel=rng.normal(size=(n, 4, 3)),
        planned_forces=rng.normal(size=(n, 4, 3)) if planned else None,
        run_id="0123456789abcdef0123456789abcdef",
    )


@pytest.mark.parametrize("planned", [True, False])
def test_round_trip(tmp_path, planned):
    s = _sim(planned=planned)
    paths = simfile.write_sim(tmp_path, s, {"falls": False, "x": np.float64(0.5)})
    assert set(paths) == {"npz", "summary"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sim.npz", "sim_summary.json"]
    back = simfile.read_sim(tmp_path)
    for k in simfile.SCHEMA:
        a, b = getattr(s, k), getattr(back, k)
        if a is None:
            assert b is None
        else:
            np.testing.assert_array_equal(a, b)
    assert back.contact.dtype == bool
    with np.load(tmp_path / "sim.npz") as d:
        assert int(d["format_version"]) == simfile.FORMAT_VERSION
        assert ("planned_forces" in d.files) == planned
    assert back.run_id == s.run_id  # the run the joints played came from, in both files
    assert simfile.read_sim_summary(tmp_path) == {"falls": False, "x": 0.5, "run_id": s.run_id}


def test_refusals_name_the_file(tmp_path):
    path = tmp_path / "sim.npz"
    with pytest.raises(RunFileError, match="sim.npz"):
        simfile.read_sim(tmp_path)  # missing
    simfile.write_sim(tmp_path, _sim(), {})
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(RunFileError, match="sim.npz"):
        simfile.read_sim(tmp_path)  # truncated
    arrays = _sim().arrays()
    np.savez(path, **arrays)
    with pytest.raises(RunFileError, match="format_version"):
        simfile.read_sim(tmp_path)  # no version
    np.savez(path, format_version=np.array(99), **arrays)
    with pytest.raises(RunFileError, match="99"):
        simfile.read_sim(tmp_path)  # another version
    js = tmp_path / "sim_summary.json"
    js.write_text(json.dumps({"falls": False}))
    with pytest.raises(RunFileError, match="sim_summary.json"):
        simfile.read_sim_summary(tmp_path)
