"""Results kept beside the compilation cache (usvjax.backend.memo): found only for
bitwise the same inputs, kind and sources, returned bitwise, recomputed when a file is
damaged, and nothing kept while the compilation cache is off."""

import json

import numpy as np
import pytest

import usvjax
from usvjax.backend import memo


@pytest.fixture
def folder(tmp_path, monkeypatch):
    monkeypatch.setattr(memo, "results_folder", lambda: tmp_path / "results")
    return tmp_path / "results"


def _counted(value):
    calls = []

    def compute():
        calls.append(1)
        return value

    return compute, calls


def test_a_result_is_found_only_for_the_same_kind_inputs_and_sources(folder, monkeypatch):
    value = np.array([-1.5 + 2.0j, -0.25 - 1e-300j, np.pi])
    inputs = {"gain": np.float64(25.0), "model": np.arange(3.0)}
    compute, calls = _counted(value)
    first = memo.memoized("k", inputs, compute)
    again = memo.memoized("k", inputs, compute)
    assert len(calls) == 1 and len(list(folder.iterdir())) == 1
    assert again.dtype == value.dtype and again.tobytes() == value.tobytes() == first.tobytes()
    nudged = inputs | {"gain": np.nextafter(np.float64(25.0), 30.0)}  # one ulp
    memo.memoized("k", nudged, compute)
    memo.memoized("other kind", inputs, compute)
    memo.memoized("k", inputs | {"gain": np.float32(25.0)}, compute)  # another dtype
    assert len(calls) == 4
    monkeypatch.setattr(memo, "source_digest", lambda: "edited sources")
    memo.memoized("k", inputs, compute)
    assert len(calls) == 5 and len(list(folder.iterdir())) == 5


def test_a_damaged_file_is_computed_again_and_replaced(folder):
    compute, calls = _counted(np.array([1.0, 2.0]))
    memo.memoized("k", (np.ones(2),), compute)
    (path,) = folder.iterdir()
    other = {"key": "not this one", "result": {"dtype": "<f8", "shape": [1], "real": [9.0]}}
    path.write_text(json.dumps(other))
    assert memo.memoized("k", (np.ones(2),), compute).tolist() == [1.0, 2.0]
    path.write_text("{not json")
    assert memo.memoized("k", (np.ones(2),), compute).tolist() == [1.0, 2.0]
    assert len(calls) == 3
    assert memo.memoized("k", (np.ones(2),), compute).tolist() == [1.0, 2.0]
    assert len(calls) == 3  # the last computation was written back


def test_nothing_is_kept_while_the_compilation_cache_is_off(monkeypatch):
    monkeypatch.setattr(memo, "_compilation_cache_dir", lambda: None)
    assert memo.results_folder() is None
    compute, calls = _counted(np.zeros(1))
    memo.memoized("k", (), compute)
    memo.memoized("k", (), compute)
    assert len(calls) == 2


def test_the_step_size_check_reads_back_the_eigenvalues_it_computed(folder):
    """The closed-loop eigenvalues kept for C4 on SET2 (under the trajectory's values and
    under its reference at t = 0) are bitwise those computed; another gain and another
    controller each have their own."""
    model = usvjax.cybership2()
    computed = usvjax.closed_loop_eigenvalues("C4", "SET2", usvjax.smc_gains(), model)
    read = usvjax.closed_loop_eigenvalues("C4", "SET2", usvjax.smc_gains(), model)
    assert read.tobytes() == computed.tobytes()
    kinds = sorted(json.loads(p.read_text())["kind"] for p in folder.iterdir())
    assert len(kinds) == 2 and all(k.startswith("closed-loop eigenvalues: C4 (") for k in kinds)
    assert kinds[0].endswith(" at a reference") and " on " in kinds[1]
    usvjax.closed_loop_eigenvalues("C4", "SET2", usvjax.smc_gains(Kv=30.0), model)
    usvjax.closed_loop_eigenvalues("C3", "SET2", usvjax.get_controller("C3").default_gains(),
                                   model)  # fmt: skip
    assert len(list(folder.iterdir())) == 6


def _mission(points):
    return usvjax.waypoint_trajectory(points, 1.0, 2.0, name="edit loop")


def test_a_path_moved_past_its_start_reads_back_the_eigenvalues(folder, monkeypatch):
    """The Jacobian reads the trajectory only at t = 0: moving a later waypoint (the first
    leg's heading kept) finds the eigenvalues kept, turning the first leg computes them
    again, and each is bitwise the eigenvalues computed with nothing kept."""
    from usvjax.simulation import stability

    made, jacobian = [], stability._closed_loop_jacobian
    monkeypatch.setattr(stability, "_closed_loop_jacobian",
                        lambda c: made.append(c.name) or jacobian(c))  # fmt: skip
    model, gains = usvjax.cybership2(), usvjax.smc_gains()
    legs = [[0.0, 0.0], [10.0, 0.0], [10.0, 8.0], [2.0, 12.0]]
    moved = [[0.0, 0.0], [10.5, 0.0], [10.0, 9.0], [2.0, 12.0]]
    turned = [[0.0, 0.0], [10.0, 1.0], [10.0, 8.0], [2.0, 12.0]]
    first = usvjax.closed_loop_eigenvalues("C4", _mission(legs), gains, model)
    again = usvjax.closed_loop_eigenvalues("C4", _mission(moved), gains, model)
    assert made == ["C4"] and again.tobytes() == first.tobytes()
    other = usvjax.closed_loop_eigenvalues("C4", _mission(turned), gains, model)
    assert made == ["C4", "C4"]
    monkeypatch.setattr(memo, "results_folder", lambda: None)
    for points, kept in ((moved, again), (turned, other)):
        fresh = usvjax.closed_loop_eigenvalues("C4", _mission(points), gains, model)
        assert fresh.tobytes() == kept.tobytes()
