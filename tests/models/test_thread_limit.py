"""``em.single_thread``: one BLAS thread inside, the thread pools found once per import state."""

import sys

from threadpoolctl import ThreadpoolController, threadpool_info

from hsmm_study.models import em


def _blas_threads() -> set[int]:
    return {pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"}


def test_single_thread_limits_blas_to_one_thread_and_restores_it():
    with ThreadpoolController().limit(limits=2, user_api="blas"):
        before = _blas_threads()
        with em.single_thread():
            assert _blas_threads() == {1}
        assert _blas_threads() == before


def test_the_controller_is_kept_until_a_module_is_imported(monkeypatch):
    with em.single_thread():
        pass
    kept = em._CONTROLLER[0]
    with em.single_thread():
        pass
    assert em._CONTROLLER[0] is kept  # no new scan of the loaded libraries
    monkeypatch.setitem(sys.modules, "_an_imported_module", object())
    with em.single_thread():
        assert _blas_threads() == {1}
    assert em._CONTROLLER[0] is not kept  # an import may have loaded a new pool
