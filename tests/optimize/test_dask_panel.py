"""The optimize panel's "Run on" choice: a Dask scheduler instead of this
machine's processes, kept in the studio's settings (needs Qt: skipped in the
core environment, which has no GUI)."""

from __future__ import annotations

import pytest

pytest.importorskip("PySide6")

from distributed import LocalCluster  # noqa: E402
from PySide6.QtCore import QSettings  # noqa: E402
from PySide6.QtWidgets import QMainWindow  # noqa: E402

from studio.gui.optimize_panel import OptimizePanel  # noqa: E402
from studio.optimize import AGASettings, run  # noqa: E402
from studio.optimize.analytic import AnalyticProblem  # noqa: E402

pytestmark = pytest.mark.timeout(300)

PROBLEM = AnalyticProblem(n=3, kind="rastrigin", centre=(0.3, -0.2, 0.5))


class Window(QMainWindow):
    """A window holding the studio's settings as the main window does."""

    def __init__(self, settings: QSettings) -> None:
        super().__init__()
        self.settings = settings
        self.panel = OptimizePanel(lambda widths: PROBLEM)
        self.setCentralWidget(self.panel)


def _window(qtbot, settings) -> Window:
    w = Window(settings)
    qtbot.addWidget(w)
    w.show()
    qtbot.waitExposed(w)
    p = w.panel
    p.population.setValue(12)
    p.generations.setValue(3)
    p.seed.setValue(4)
    return w


def test_panel_runs_on_a_scheduler_and_remembers_it(qtbot, tmp_path):
    settings = QSettings(str(tmp_path / "settings.ini"), QSettings.Format.IniFormat)
    local = run(PROBLEM, AGASettings(population=12, generations=3, seed=4, workers=1))
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, silence_logs=50) as cluster:
        w = _window(qtbot, settings)
        panel = w.panel
        assert panel.scheduler.text() == ""  # nothing remembered yet: this machine
        panel.scheduler.setText(cluster.scheduler_address)
        with qtbot.waitSignal(panel.runFinished, timeout=240_000) as finished:
            panel.start_button.click()
            assert "the Dask cluster at " + cluster.scheduler_address in panel.activity.text()
            assert not panel.scheduler.isEnabled()
        outcome = finished.args[0]
        assert outcome.ok, outcome.error
        assert outcome.result.best_x == local.best_x
        assert [r.deterministic() for r in outcome.result.history] == [
            r.deterministic() for r in local.history]
    assert settings.value("optimize/scheduler") == cluster.scheduler_address
    # a new window of the studio starts with the remembered choice
    again = _window(qtbot, settings)
    assert again.panel.scheduler.text() == cluster.scheduler_address


def test_panel_refuses_a_mistyped_scheduler_in_one_line(qtbot, tmp_path):
    settings = QSettings(str(tmp_path / "settings.ini"), QSettings.Format.IniFormat)
    w = _window(qtbot, settings)
    w.panel.scheduler.setText("tcp://host name:8786")
    w.panel.start_button.click()
    assert not w.panel.running
    text = w.panel.activity.text()
    assert text == ("Run on: scheduler must be an address like tcp://HOST:8786, "
                    "got 'tcp://host name:8786'")
    assert settings.value("optimize/scheduler") is None
