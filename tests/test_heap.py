"""The heap setting of the optimisation loops and large evaluations (scraperflow.heap ``roomy_heap``)."""

from __future__ import annotations

import pytest

from scraperflow import heap as engines


class _Recorder:
    def __init__(self):
        self.calls = []

    def __call__(self, param, value):
        self.calls.append((param, value))
        return 1


def test_roomy_heap_sets_the_top_pad_for_the_loop_and_restores_the_default(monkeypatch):
    rec = _Recorder()
    monkeypatch.setattr(engines, "_glibc_mallopt", lambda: rec)
    monkeypatch.delenv("MALLOC_TOP_PAD_", raising=False)
    with engines.roomy_heap():
        assert rec.calls == [(-2, 64 * 1024 * 1024)]  # M_TOP_PAD = -2 in glibc's malloc.h
    assert rec.calls[-1] == (-2, 128 * 1024)  # mallopt(3): the default top pad


def test_roomy_heap_restores_after_an_error_and_keeps_a_larger_user_setting(monkeypatch):
    rec = _Recorder()
    monkeypatch.setattr(engines, "_glibc_mallopt", lambda: rec)
    monkeypatch.setenv("MALLOC_TOP_PAD_", str(256 * 1024 * 1024))
    with pytest.raises(RuntimeError), engines.roomy_heap():
        raise RuntimeError("the loop failed")
    assert rec.calls == [(-2, 256 * 1024 * 1024), (-2, 256 * 1024 * 1024)]


def test_roomy_heap_is_nothing_without_glibc(monkeypatch):
    monkeypatch.setattr(engines, "sys_is_glibc", lambda: False)
    assert engines._glibc_mallopt() is None
    with engines.roomy_heap():
        pass


@pytest.mark.skipif(not engines.sys_is_glibc(), reason="glibc only")
def test_roomy_heap_calls_the_real_mallopt():
    assert engines._glibc_mallopt() is not None
    with engines.roomy_heap():
        pass


def test_nested_blocks_keep_the_outer_setting_until_the_outer_block_ends(monkeypatch):
    rec = _Recorder()
    monkeypatch.setattr(engines, "_glibc_mallopt", lambda: rec)
    monkeypatch.delenv("MALLOC_TOP_PAD_", raising=False)
    with engines.roomy_heap():
        with engines.roomy_heap():  # an evaluation inside a loop
            pass
        assert rec.calls == [(-2, 64 * 1024 * 1024)]  # not reset by the inner block
    assert rec.calls == [(-2, 64 * 1024 * 1024), (-2, 128 * 1024)]


def test_the_optimisation_loops_and_the_fast_evaluator_use_it():
    import inspect

    from scraperflow import model
    from scraperflow.optimize import engines as eng

    assert eng.roomy_heap is engines.roomy_heap and model.roomy_heap is engines.roomy_heap
    assert "with roomy_heap()" in inspect.getsource(model.evaluate_params_batch)
