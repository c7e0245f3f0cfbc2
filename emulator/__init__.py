"""Repository shim, not the package: the Python package `emulator` is emulator/emulator/.

Why this file exists: `python -m pytest`, `python -m emulator` and `python -m emulator.bench` put
the current directory first on sys.path. Run from the repository root, this directory (harness
sources, tests, make fragment) would then shadow the installed package as an empty namespace
package, and `from emulator import Emulator` would fail. So when Python finds this directory first,
it becomes the real package: its search path is pointed at emulator/emulator/ and that package's
__init__ is run here. Imported from anywhere else, the editable install finds emulator/emulator/
directly and this file is never read.
"""
import os as _os

__path__ = [_os.path.join(_os.path.dirname(_os.path.abspath(__file__)), "emulator")]
__file__ = _os.path.join(__path__[0], "__init__.py")
with open(__file__, encoding="utf-8") as _f:
    exec(compile(_f.read(), __file__, "exec"))
del _f, _os
