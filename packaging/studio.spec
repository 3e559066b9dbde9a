# -*- mode: python -*-
# One-folder PyInstaller bundle of Buckle Studio (the window and the CLI).
#   bash packaging/build-linux.sh          (Linux; see packaging/README.md)
#   .venv/bin/pyinstaller packaging/studio.spec --noconfirm
#
# VTK: `vtkmodules.all` would pull every VTK module (554 MB here, the
# VTK-m/viskores filters alone ~150 MB). The bundle lists the compiled VTK
# modules the running studio imports (pyvista, pyvistaqt, the 3D view and the
# animation export: read from sys.modules after `studio gui hemisphere
# --screenshot`); the vtkmodules hooks of pyinstaller-hooks-contrib add the
# modules each of them links against. Anything else VTK that pyvista's
# lazily-imported code names is left out: the studio never calls it, and
# `vtk` (the old all-in-one module pyvista._vtk falls back to) is excluded.
# The GA's worker processes are spawned from the bundle's executable:
# studio/launcher.py calls multiprocessing.freeze_support() first thing, and
# PyInstaller's multiprocessing runtime hook makes that work on Linux/macOS.
import os
import sys
from pathlib import Path

from PyInstaller.utils.hooks import collect_data_files, collect_submodules, copy_metadata

ROOT = Path(SPECPATH).parent  # noqa: F821 -- defined by PyInstaller

VTK_MODULES = [
    "vtkChartsCore", "vtkCommonColor", "vtkCommonCore", "vtkCommonDataModel",
    "vtkCommonExecutionModel", "vtkCommonMath", "vtkCommonMisc", "vtkCommonSystem",
    "vtkCommonTransforms", "vtkFiltersCore", "vtkFiltersGeneral", "vtkFiltersGeometry",
    "vtkFiltersPython", "vtkFiltersSources", "vtkIOCore", "vtkIOImage", "vtkImagingCore",
    "vtkImagingMath", "vtkImagingSources", "vtkInteractionStyle", "vtkInteractionWidgets",
    "vtkParallelCore", "vtkPythonContext2D", "vtkRenderingAnnotation",
    "vtkRenderingContext2D", "vtkRenderingContextOpenGL2", "vtkRenderingCore",
    "vtkRenderingFreeType", "vtkRenderingHyperTreeGrid", "vtkRenderingLabel",
    "vtkRenderingMatplotlib", "vtkRenderingOpenGL2", "vtkRenderingUI", "vtkRenderingVolume",
    "vtkRenderingVolumeOpenGL2", "vtkViewsContext2D", "vtkViewsCore",
]

hidden = [f"vtkmodules.{m}" for m in VTK_MODULES] + [
    "vtkmodules.util.numpy_support",
    "vtkmodules.util.data_model",
    "vtkmodules.util.execution_model",
    "vtkmodules.numpy_interface.dataset_adapter",
    "PySide6.QtCharts",
    "PySide6.QtOpenGL",
    "PySide6.QtOpenGLWidgets",
    "PySide6.QtSvg",  # the window icon is an SVG
    "numba",
    "deap",
    "ezdxf",
    "shapely",
    "manifold3d",  # trimesh's boolean engine for the export's platform.stl (imported lazily)
    "trimesh",
    "matplotlib.backends.backend_agg",
] + collect_submodules("studio")

# the user guide (Help) and the images it shows, found through resource_root()/docs
guide = [(str(ROOT / "docs" / "gui.md"), "resources/docs")] + [
    (str(p), "resources/docs/images") for p in sorted((ROOT / "docs" / "images").glob("gui-*"))
]
datas = [
    (str(ROOT / "resources" / "presets"), "resources/presets"),
    (str(ROOT / "resources" / "icons"), "resources/icons"),
] + guide + collect_data_files("pyvista") + copy_metadata("moocore")  # moocore reads its version

# Left out on purpose: the ffmpeg binary of imageio-ffmpeg (172 MB; GIF
# animations still work through pillow, MP4 needs STUDIO_BUNDLE_FFMPEG=1 at
# build time), the Dask client (the cluster extra: a lab's headless runs,
# never the desktop), Qt's QML/Quick stack (pulled only by the virtual-keyboard
# input plugin) and the test tooling (pyvista imports mypy's plugin API only
# where mypy is installed, and mypy's compiled core escapes the analysis).
excludes = ["tkinter", "PyQt5", "PyQt6", "PySide2", "IPython", "pytest", "mypy", "mypyc",
            "vtk", "vtkmodules.all", "vtkmodules.web", "vtkmodules.test",
            "dask", "distributed", "PySide6.QtQml", "PySide6.QtQuick"]
if os.environ.get("STUDIO_BUNDLE_FFMPEG") != "1":
    excludes.append("imageio_ffmpeg")

a = Analysis(  # noqa: F821
    [str(ROOT / "studio" / "launcher.py")],
    pathex=[str(ROOT)],
    hiddenimports=hidden,
    datas=datas,
    excludes=excludes,
    noarchive=False,
    # numba caches a kernel beside the file its code names: from the archive
    # that name is relative ("studio/mechanics/element.py"), so the cache
    # moved with the working directory (a recompile per folder launched
    # from, and a launch inside a checkout wrote into the checkout's cache).
    # As plain files the solver's modules have their absolute path in the
    # bundle: one cache, in the bundle or, read-only, the user's cache folder.
    module_collection_mode={"studio.mechanics": "py"},
)

# Qt plugins the studio never loads, and the libraries only they need.
UNUSED_QT = ("platforminputcontexts", "libQt6VirtualKeyboard", "libQt6Qml", "libQt6Quick",
             "imageformats/libqpdf", "libQt6Pdf", "platformthemes/libqgtk3",
             "egldeviceintegrations", "libQt6EglFs")


def wanted(entry) -> bool:
    dest = entry[0].replace(os.sep, "/")
    return not any(part in dest for part in UNUSED_QT)


a.binaries = [b for b in a.binaries if wanted(b)]
a.datas = [d for d in a.datas if wanted(d)]

pyz = PYZ(a.pure)  # noqa: F821
exe = EXE(  # noqa: F821
    pyz,
    a.scripts,
    [],
    exclude_binaries=True,
    name="buckle-studio",
    # a console executable: the CLI's output and one-line refusals reach the
    # terminal. Only Windows shows it as a console window beside the studio's:
    # STUDIO_BUNDLE_WINDOWED=1 builds a window-only executable there.
    console=os.environ.get("STUDIO_BUNDLE_WINDOWED") != "1",
)
coll = COLLECT(  # noqa: F821
    exe,
    a.binaries,
    a.datas,
    strip=False,
    upx=False,
    name="buckle-studio",
)
if sys.platform == "darwin":  # a double-clickable Buckle Studio.app around the folder
    app = BUNDLE(  # noqa: F821
        coll,
        name="Buckle Studio.app",
        bundle_identifier="org.bucklestudio.studio",
        info_plist={"NSHighResolutionCapable": True},
    )
