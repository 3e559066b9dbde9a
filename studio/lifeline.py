"""Child processes of the studio end when the studio ends, however it ends.

A spawned child (the GUI's live solve and thumbnails, the optimiser's
evaluation workers) is normally stopped by its parent's shutdown. When the
parent is killed (SIGKILL, a crash, the session closing), nothing stops it:
it waits for work forever, and because it holds the multiprocessing resource
tracker's pipe, the tracker lives on too.

So each child calls :func:`die_with_parent` first thing. A daemon thread
waits on the end of a pipe only the parent holds open (multiprocessing's
parent sentinel: at end-of-file the parent is gone) and, as a portable
fallback (no sentinel, or the pipe leaked into another process by fork),
notices the child being re-parented (``os.getppid()`` changes). Either way the
child exits at once; the tracker then sees end-of-file and exits as well.

Linux's ``prctl(PR_SET_PDEATHSIG)`` is not used: it fires when the *thread*
that spawned the child ends, and the live child is spawned from the window's
worker thread, the optimiser's from its task thread.

Standard library only, outside every layer of the core, so the GUI and the
compute core (studio.optimize) may both call it in their children.
"""

from __future__ import annotations

import multiprocessing
import os
import threading

POLL_S = 0.25  # the re-parenting check's period (seconds): a killed studio's children go within it


def _parent_gone(parent_pid: int) -> bool:
    return os.getppid() != parent_pid


def _watch(parent_pid: int, sentinel: int | None, exit_code: int) -> None:
    from multiprocessing.connection import wait

    while True:
        if sentinel is not None:
            try:
                ready = wait([sentinel], timeout=POLL_S)
            except OSError:  # the sentinel is unusable: poll the parent's pid only
                sentinel, ready = None, []
            if ready:
                os._exit(exit_code)  # no cleanup to wait for: the parent is gone
        else:
            threading.Event().wait(POLL_S)
        if _parent_gone(parent_pid):
            os._exit(exit_code)


def die_with_parent(parent_pid: int | None = None, exit_code: int = 0) -> threading.Thread | None:
    """In a child process: exit as soon as the parent process has ended.

    ``parent_pid`` defaults to multiprocessing's record of the parent (or
    ``os.getppid()``). Returns the watching daemon thread, or None when the
    parent is already gone (then the call does not return: the child exits).
    """
    parent = multiprocessing.parent_process()
    if parent_pid is None:
        parent_pid = parent.pid if parent is not None and parent.pid else os.getppid()
    if _parent_gone(parent_pid):
        os._exit(exit_code)
    sentinel = getattr(parent, "sentinel", None) if parent is not None else None
    thread = threading.Thread(target=_watch, args=(parent_pid, sentinel, exit_code),
                              name="die-with-parent", daemon=True)
    thread.start()
    return thread
