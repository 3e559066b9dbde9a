"""A tiny optimisation run from the panel, in the background, and Apply best."""

from __future__ import annotations

from dataclasses import replace

from gui_helpers import answer_questions, save_shot
from PySide6.QtCore import Qt

from studio import workspace


def test_tiny_run_from_panel_then_apply_best(make_window, qtbot):
    w = make_window("hemisphere")
    # a coarser mesh keeps the test's 18 solves cheap (an undoable settings change)
    w.apply_settings(replace(workspace.settings_of(w.state.document), elements=24))
    panel = w.optimize_panel
    panel.population.setValue(6)
    panel.generations.setValue(2)
    panel.workers.setValue(1)
    panel.seed.setValue(3)
    reports = []
    panel.generationReported.connect(reports.append)
    with qtbot.waitSignal(panel.runFinished, timeout=240_000) as finished:
        qtbot.mouseClick(panel.start_button, Qt.MouseButton.LeftButton)
        assert panel.running and not panel.start_button.isEnabled()
        # the designer keeps working while it runs: undo/redo and the views respond
        assert w.layout_view.isEnabled()
    outcome = finished.args[0]
    assert outcome.ok, outcome.error
    result = outcome.result
    assert not result.cancelled and result.generations_done == 2
    assert [r.generation for r in reports] == [0, 1, 2]
    assert panel.best_series.count() == 3 and panel.mean_series.count() >= 1
    assert panel.progress.value() == 100
    assert not panel.running and panel.apply_button.isEnabled()
    save_shot(w, "08_optimized")

    before = w.state.document
    qtbot.mouseClick(panel.apply_button, Qt.MouseButton.LeftButton)
    best = workspace.sample_points(w.state.document).points[1]
    assert tuple(best) == tuple(result.best_design["points"][0])
    assert w.undo_stack.undoText() == "Apply best design"
    w.undo_action.trigger()
    assert w.state.document == before


def test_stop_a_running_optimisation(make_window, qtbot):
    w = make_window("hemisphere", solve=False)
    panel = w.optimize_panel
    panel.population.setValue(4)
    panel.generations.setValue(50)
    panel.workers.setValue(1)
    with qtbot.waitSignal(panel.runFinished, timeout=240_000) as finished:
        panel.start_button.click()
        qtbot.waitUntil(lambda: panel.pause_button.isEnabled(), timeout=5000)
        panel.pause_button.click()
        assert panel.resume_button.isEnabled()
        panel.resume_button.click()
        panel.stop_button.click()
    assert finished.args[0].ok and finished.args[0].result.cancelled
    assert panel.start_button.isEnabled()


def test_closing_during_a_run_asks_first(make_window, qtbot, monkeypatch):
    from PySide6.QtWidgets import QMessageBox

    w = make_window("hemisphere", solve=False)
    panel = w.optimize_panel
    panel.population.setValue(4)
    panel.generations.setValue(50)
    panel.workers.setValue(1)
    panel.start_button.click()
    asked = []

    answer_questions(monkeypatch, QMessageBox.StandardButton.No, asked)
    assert not w.close()  # refused: the run goes on
    assert asked and "optimization is running" in asked[0] and panel.running
    answer_questions(monkeypatch, QMessageBox.StandardButton.Yes, asked)
    assert w.close()
    assert not panel.running


def _cheap(w):
    # a coarse mesh: the run's evaluations take ~0.1 s each
    w.apply_settings(replace(workspace.settings_of(w.state.document), elements=12))


def _small_run(make_window, population: int, generations: int):
    """A hemisphere window on the coarse mesh with a one-process run of that size set up."""
    w = make_window("hemisphere", solve=False)
    _cheap(w)
    panel = w.optimize_panel
    panel.population.setValue(population)
    panel.generations.setValue(generations)
    panel.workers.setValue(1)
    return w, panel


def test_failed_evaluations_are_explained_by_reason_and_progress_says_what_runs(
        make_window, qtbot):
    w, panel = _small_run(make_window, 8, 1)
    panel.seed.setValue(1)
    explained = []
    panel.failuresExplained.connect(lambda text, reasons: explained.append((text, reasons)))
    with qtbot.waitSignal(panel.runFinished, timeout=240_000) as finished:
        panel.start_button.click()
        # no per-evaluation progress exists: a busy bar and words, not "0 %, ETA –"
        assert panel.progress.maximum() == 0
        assert "evaluating the initial population: 8 designs" in panel.activity.text()
    result = finished.args[0].result
    assert result.failures > 0  # this seed's designs near the rim cannot be built
    text, reasons = explained[-1]
    assert text == f"{result.failures} of {result.evaluations} evaluations failed"
    counts = [int(line.split(" × ", 1)[0]) for line in reasons]
    assert sum(counts) == result.failures and counts == sorted(counts, reverse=True)
    assert any("leaves D" in line for line in reasons)
    entry = w.messages.find("optimize")[-1]
    assert entry.text == text and list(entry.details) == reasons
    assert "failed (reasons" in panel.best_label.text()
    assert reasons[0] in panel.best_label.toolTip()
    assert panel.progress.maximum() == 100 and panel.progress.value() == 100

    # a new run starts on its own scale, not the last run's
    top_before = panel.y_axis.max()
    panel.generations.setValue(7)
    with qtbot.waitSignal(panel.runFinished, timeout=240_000):
        panel.start_button.click()
        assert panel.x_axis.max() == 7 and panel.y_axis.max() == 1.0 != top_before
        assert panel.best_series.count() == 0
        panel.stop_button.click()


def test_eta_is_frozen_while_paused(make_window, qtbot):
    w, panel = _small_run(make_window, 4, 50)
    reports = []
    panel.generationReported.connect(reports.append)
    with qtbot.waitSignal(panel.runFinished, timeout=240_000):
        panel.start_button.click()
        qtbot.waitUntil(lambda: len(reports) >= 2, timeout=120_000)
        assert panel.eta_label.text().startswith("ETA ")
        panel.pause_button.click()
        n = len(reports)
        state = panel._state
        # "paused" only once the run is really held: until the evaluations under way
        # are done it says "pausing…", and the ETA no longer counts in either case
        if not state.holding.is_set():
            assert panel.eta_label.text() == "pausing…"
            assert "pause requested" in panel.activity.text()
        qtbot.waitUntil(state.holding.is_set, timeout=60_000)
        qtbot.waitUntil(lambda: panel.eta_label.text() == "paused", timeout=1000)
        assert "Resume" in panel.activity.text()
        held = len(reports)
        qtbot.wait(1500)  # held: no generation ends and the ETA stays frozen
        assert len(reports) == held and panel.eta_label.text() == "paused"
        panel.resume_button.click()
        assert panel.eta_label.text().startswith("ETA ")
        qtbot.waitUntil(lambda: len(reports) >= n + 2, timeout=120_000)
        assert panel.eta_label.text().startswith("ETA ")
        panel.stop_button.click()


def test_a_pause_during_the_initial_population_stops_the_busy_bar(make_window, qtbot):
    """Held before generation 0, the bar kept its busy animation under 'paused'."""
    w, panel = _small_run(make_window, 8, 5)
    assert panel.workers.text() == "1 process"  # not "1 processes"
    with qtbot.waitSignal(panel.runFinished, timeout=240_000):
        panel.start_button.click()
        assert panel.progress.maximum() == 0  # busy: no generation yet
        panel.pause_button.click()
        state = panel._state
        qtbot.waitUntil(state.holding.is_set, timeout=60_000)
        qtbot.waitUntil(lambda: panel.eta_label.text() == "paused", timeout=1000)
        assert panel.progress.maximum() == 100  # held: a still bar, not an animation
        panel.resume_button.click()
        assert panel.progress.maximum() == (0 if panel.best_series.count() == 0 else 100)
        panel.stop_button.click()
    panel.workers.setValue(2)
    assert panel.workers.text() == "2 processes"


def _tick_positions(axis):
    from PySide6.QtCharts import QValueAxis

    lo, hi = axis.min(), axis.max()
    if axis.tickType() == QValueAxis.TickType.TicksDynamic:
        out, t = [], axis.tickAnchor()
        while t <= hi + 1e-9:
            if t >= lo - 1e-9:
                out.append(t)
            t += axis.tickInterval()
        return out
    n = axis.tickCount()
    return [lo + (hi - lo) * k / (n - 1) for k in range(n)]


def test_generation_ticks_are_whole_generations_in_a_narrow_dock(make_window):
    """With 9 ticks over 50 generations the labels read 0, 5, 11, 16, … at 5.6,
    11.1, …: the chart placed generation 11 where 11.1 was."""
    w = make_window("hemisphere", solve=False)
    panel = w.optimize_panel
    for width in (300, 420, 900):
        panel.chart_view.setFixedWidth(width)
        for generations in (3, 7, 50, 137, 1000):
            panel.generations.setValue(generations)
            ticks = _tick_positions(panel.x_axis)
            assert all(abs(t - round(t)) < 1e-9 for t in ticks), (width, generations, ticks)
            assert 2 <= len(ticks) <= 11, (width, generations, ticks)
            label_px = panel.fontMetrics().horizontalAdvance(str(generations)) + 14
            assert len(ticks) * label_px <= width, (width, generations, ticks)


def test_cmaes_from_the_current_design_is_chosen_in_the_panel(make_window, qtbot):
    w, panel = _small_run(make_window, 6, 1)
    panel.method.setCurrentIndex(panel.method.findData("cmaes"))
    panel.from_design.setChecked(True)
    settings = panel.settings()
    assert settings.method == "cmaes" and settings.seed_start
    with qtbot.waitSignal(panel.runFinished, timeout=240_000) as finished:
        panel.start_button.click()
    result = finished.args[0].result
    assert result.settings["method"] == "cmaes"
    # the current design (the straight meridian) was in the first generation
    start = w.optimize_panel._problem_factory(False)
    assert result.best_fitness <= start.evaluate(start.start).fitness + 1e-12
