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
