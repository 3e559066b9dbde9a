"""The PySide6 + pyvistaqt desktop studio. The only package that imports Qt/VTK."""
