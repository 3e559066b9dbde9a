"""The latest-request worker: one thread, newer requests make pending ones stale."""

from __future__ import annotations

import threading

from studio.gui.workers import LatestRequestWorker, running_threads


def test_newer_request_replaces_pending_one(qtbot):
    gate = threading.Event()
    seen, threads = [], set()

    def slow(x):
        threads.add(threading.get_ident())
        if x == 1:
            gate.wait(10)  # hold the worker on the first request
        seen.append(x)
        if x == "boom":
            raise ValueError("bad design")
        return x * 10

    worker = LatestRequestWorker(slow)
    results = []
    worker.finished.connect(results.append)
    try:
        worker.submit(1)
        qtbot.waitUntil(lambda: bool(threads), timeout=5000)  # 1 is being computed
        for x in (2, 3, 4):
            worker.submit(x)  # 2 and 3 become stale while 1 runs
        assert worker.busy
        gate.set()
        qtbot.waitUntil(lambda: not worker.busy, timeout=5000)
        assert seen == [1, 4]
        assert [o.result for o in results] == [10, 40]
        assert worker.stale_count == 2
        assert threads and threading.get_ident() not in threads  # never the GUI thread
        with qtbot.waitSignal(worker.finished, timeout=5000) as failed:
            worker.submit("boom")
        assert not failed.args[0].ok and failed.args[0].error == "bad design"
    finally:
        worker.shutdown()
    assert not running_threads()


def test_synchronous_mode_runs_in_caller(qtbot):
    worker = LatestRequestWorker(lambda x: threading.get_ident(), synchronous=True)
    with qtbot.waitSignal(worker.finished, timeout=1000) as done:
        worker.submit(0)
    assert done.args[0].result == threading.get_ident()
    worker.shutdown()


def test_first_solve_says_assembling_with_a_busy_bar_until_the_shape(make_window, qtbot):
    """Start-up: no "ready" over an empty 3D view while the first solve runs."""
    w = make_window(None, synchronous=False)
    w.load_initial("hemisphere")
    qtbot.waitUntil(lambda: w.live.busy, timeout=5_000)  # posted after the 30 ms throttle
    assert w._last_result is None  # the child is still assembling
    assert w.busy_bar.isVisible()
    assert w.statusBar().currentMessage() == "assembling…"
    qtbot.waitUntil(lambda: w._last_result is not None, timeout=120_000)
    qtbot.waitUntil(lambda: not w.live.busy, timeout=10_000)
    assert not w.busy_bar.isVisible()
    assert w.statusBar().currentMessage().startswith("assembled")


def _same_numbers(a: dict, b: dict) -> bool:
    """Equal dicts of floats, NaN (an undefined error, e.g. δθ) equal to NaN."""
    import math

    return a.keys() == b.keys() and all(
        a[k] == b[k] or (math.isnan(a[k]) and math.isnan(b[k])) for k in a)


def test_prestarted_child_answers_the_same_first_design_from_its_result():
    """``studio gui`` starts the child before the window; its first answer is that solve."""
    import time

    from studio import workspace
    from studio.gui import live

    doc = workspace.preset_document("hemisphere")
    live.prestart(doc)
    solver = live.ProcessLiveSolve()
    try:
        time.sleep(0.1)
        request_doc = workspace.preset_document("hemisphere")  # equal, not the same object
        first = solver(live.LiveRequest(request_doc))
        assert live._PRESTARTED is None  # adopted, not a second child
        # (a copy: the result crossed the process boundary)
        assert first.document == request_doc and first.ribbons and not first.solve_error
        reference = live.LiveSolve()(live.LiveRequest(doc))
        assert _same_numbers(first.errors, reference.errors)  # the real solve of that design
        t0 = time.perf_counter()
        again = solver(live.LiveRequest(request_doc))
        assert time.perf_counter() - t0 < 0.5 * max(reference.solve_seconds, 0.2)
        assert _same_numbers(again.errors, first.errors)
    finally:
        solver.close()
        live.discard_prestarted()
