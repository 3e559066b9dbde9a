"""The optimize panel's and the settings dialog's "Run on" choice: a Dask scheduler instead of this
machine's processes, kept in the studio's settings (needs Qt: skipped in the
core environment, which has no GUI)."""

from __future__ import annotations

import pytest

pytest.importorskip("PySide6")

from distributed import LocalCluster
from PySide6.QtCore import QSettings
from PySide6.QtWidgets import QMainWindow

from studio.gui.optimize_panel import OptimizePanel
from studio.gui.settings_dialog import DesignSettings, SettingsDialog
from studio.optimize import AGASettings, run
from studio.optimize.analytic import AnalyticProblem

pytestmark = pytest.mark.timeout(300)

PROBLEM = AnalyticProblem(n=3, kind="rastrigin", centre=(0.3, -0.2, 0.5))


class Window(QMainWindow):
    """A window holding the studio's settings as the main window does."""

    def __init__(self, settings: QSettings) -> None:
        super().__init__()
        self.settings = settings
        self.optimize_panel = OptimizePanel(lambda widths: PROBLEM)
        self.setCentralWidget(self.optimize_panel)


def _window(qtbot, settings) -> Window:
    w = Window(settings)
    qtbot.addWidget(w)
    w.show()
    qtbot.waitExposed(w)
    p = w.optimize_panel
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
        panel = w.optimize_panel
        assert panel.scheduler.text() == ""  # nothing remembered yet: this machine
        panel.scheduler.setText(cluster.scheduler_address)
        assert not panel.workers.isEnabled()  # the cluster's size is its own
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
    assert again.optimize_panel.scheduler.text() == cluster.scheduler_address
    again.optimize_panel.scheduler.clear()
    assert again.optimize_panel.workers.isEnabled()


def test_panel_refuses_a_mistyped_scheduler_in_one_line(qtbot, tmp_path):
    settings = QSettings(str(tmp_path / "settings.ini"), QSettings.Format.IniFormat)
    w = _window(qtbot, settings)
    w.optimize_panel.scheduler.setText("tcp://host name:8786")
    w.optimize_panel.start_button.click()
    assert not w.optimize_panel.running
    text = w.optimize_panel.activity.text()
    assert text == ("Run on: scheduler must be an address like tcp://HOST:8786, "
                    "got 'tcp://host name:8786'")
    assert settings.value("optimize/scheduler") is None


def test_settings_dialog_keeps_run_on_and_gives_it_to_the_panel(qtbot, tmp_path):
    settings = QSettings(str(tmp_path / "settings.ini"), QSettings.Format.IniFormat)
    settings.setValue("optimize/scheduler", "tcp://head:8786")
    w = _window(qtbot, settings)
    dialog = SettingsDialog(DesignSettings(), w)
    qtbot.addWidget(dialog)
    assert dialog.scheduler.text() == "tcp://head:8786"  # the remembered choice
    dialog.scheduler.setText("tcp://head :8786")
    dialog.accept()
    assert dialog.result() != SettingsDialog.DialogCode.Accepted
    assert "scheduler must be an address like tcp://HOST:8786" in dialog.scheduler_message.text()
    assert settings.value("optimize/scheduler") == "tcp://head:8786"
    dialog.scheduler.setText("  tcp://10.0.0.5:8786 ")
    dialog.accept()
    assert dialog.result() == SettingsDialog.DialogCode.Accepted
    assert settings.value("optimize/scheduler") == "tcp://10.0.0.5:8786"
    assert w.optimize_panel.scheduler.text() == "tcp://10.0.0.5:8786"
    assert w.optimize_panel.settings().scheduler == "tcp://10.0.0.5:8786"
    # empty: this machine again
    again = SettingsDialog(DesignSettings(), w)
    qtbot.addWidget(again)
    again.scheduler.clear()
    again.accept()
    assert settings.value("optimize/scheduler") == ""
    assert w.optimize_panel.settings().scheduler is None
