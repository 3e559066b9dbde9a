"""On a 1280 x 720 X screen without a window manager (bare Xvfb, VNC) the window
opens inside the screen: at its 1500 x 920 default the Optimize and Errors docks
were past the screen's right edge and the Messages dock below its bottom."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import pytest

SCRIPT = """
from PySide6.QtWidgets import QApplication
from studio.gui.main_window import MainWindow
app = QApplication([])
w = MainWindow(synchronous=True, solve=False, offer_recovery=False)
w.show()
app.processEvents()
room = app.primaryScreen().availableGeometry()
g = w.frameGeometry()
print(room.width(), room.height(), g.x(), g.y(), g.width(), g.height())
w.setWindowModified(False)
w.close()
"""


@pytest.fixture
def small_screen():
    if shutil.which("Xvfb") is None:
        pytest.skip("needs Xvfb to make a 1280 x 720 screen")
    read, write = os.pipe()
    server = subprocess.Popen(["Xvfb", "-displayfd", str(write), "-screen", "0",
                               "1280x720x24", "-nolisten", "tcp"],
                              pass_fds=(write,), stderr=subprocess.DEVNULL)
    os.close(write)
    with os.fdopen(read) as pipe:
        display = pipe.readline().strip()
    try:
        yield f":{display}"
    finally:
        server.terminate()
        server.wait(timeout=10)


def test_window_opens_inside_a_1280_x_720_screen(small_screen, tmp_path):
    env = dict(os.environ, DISPLAY=small_screen, QT_QPA_PLATFORM="xcb",
               XDG_CONFIG_HOME=str(tmp_path), XDG_DATA_HOME=str(tmp_path))
    done = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True,
                          env=env, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    room_w, room_h, x, y, w, h = map(int, done.stdout.split()[-6:])
    assert (room_w, room_h) == (1280, 720)
    assert x >= 0 and y >= 0 and x + w <= room_w and y + h <= room_h, (x, y, w, h)
