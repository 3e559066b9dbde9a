# -*- mode: python -*-
# One-folder PyInstaller bundle of the Buckle Studio window.
#   .venv/bin/pip install pyinstaller
#   .venv/bin/pyinstaller packaging/studio.spec --noconfirm
# VTK loads most of its modules dynamically, so PyInstaller's analysis misses
# them: list the ones pyvista and pyvistaqt need (pyvista's pyvistaqt-exe
# main.spec does the same). The GA's worker processes are spawned from the
# bundle's executable; studio/launcher.py calls multiprocessing.freeze_support.
from pathlib import Path

from PyInstaller.utils.hooks import collect_data_files, collect_submodules

ROOT = Path(SPECPATH).parent  # noqa: F821 -- defined by PyInstaller

hidden = [
    "vtkmodules",
    "vtkmodules.all",
    "vtkmodules.util.numpy_support",
    "vtkmodules.util.data_model",
    "vtkmodules.util.execution_model",
    "vtkmodules.numpy_interface.dataset_adapter",
    "vtkmodules.qt.QVTKRenderWindowInteractor",
    "vtkmodules.vtkCommonColor",
    "vtkmodules.vtkCommonCore",
    "vtkmodules.vtkCommonDataModel",
    "vtkmodules.vtkCommonExecutionModel",
    "vtkmodules.vtkCommonMath",
    "vtkmodules.vtkCommonTransforms",
    "vtkmodules.vtkFiltersCore",
    "vtkmodules.vtkFiltersGeneral",
    "vtkmodules.vtkFiltersGeometry",
    "vtkmodules.vtkFiltersSources",
    "vtkmodules.vtkFiltersExtraction",
    "vtkmodules.vtkFiltersModeling",
    "vtkmodules.vtkFiltersTexture",
    "vtkmodules.vtkImagingCore",
    "vtkmodules.vtkIOCore",
    "vtkmodules.vtkIOGeometry",
    "vtkmodules.vtkIOImage",
    "vtkmodules.vtkIOLegacy",
    "vtkmodules.vtkIOXML",
    "vtkmodules.vtkInteractionStyle",
    "vtkmodules.vtkInteractionWidgets",
    "vtkmodules.vtkRenderingAnnotation",
    "vtkmodules.vtkRenderingCore",
    "vtkmodules.vtkRenderingFreeType",
    "vtkmodules.vtkRenderingLabel",
    "vtkmodules.vtkRenderingOpenGL2",
    "vtkmodules.vtkRenderingUI",
    "vtkmodules.vtkRenderingVolumeOpenGL2",
    "PySide6.QtCharts",
    "PySide6.QtOpenGL",
    "PySide6.QtOpenGLWidgets",
    "scipy.special._cdflib",
    "numba",
    "deap",
    "ezdxf",
    "shapely",
    "trimesh",
    "matplotlib.backends.backend_agg",
] + collect_submodules("studio")

datas = [
    (str(ROOT / "resources" / "presets"), "resources/presets"),
    (str(ROOT / "resources" / "icons"), "resources/icons"),
] + collect_data_files("pyvista") + collect_data_files("matplotlib")

a = Analysis(  # noqa: F821
    [str(ROOT / "studio" / "launcher.py")],
    pathex=[str(ROOT)],
    hiddenimports=hidden,
    datas=datas,
    excludes=["tkinter", "PyQt5", "PyQt6", "PySide2", "IPython"],
    noarchive=False,
)
pyz = PYZ(a.pure)  # noqa: F821
exe = EXE(  # noqa: F821
    pyz,
    a.scripts,
    [],
    exclude_binaries=True,
    name="buckle-studio",
    console=False,
)
coll = COLLECT(  # noqa: F821
    exe,
    a.binaries,
    a.datas,
    strip=False,
    upx=False,
    name="buckle-studio",
)
