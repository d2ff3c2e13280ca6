"""The compiled extension wamsep._core (pybind11, python/*.cpp): the library's metric, sweeps and
bases. Where it is not built or not installed, the same names exist and raise an ImportError that
says how to get it, so that the pure-Python parts (capture, dump writer, basis reader, steering)
work without it."""
from pathlib import Path
from typing import Any, Callable, Dict

ANALYSIS_FUNCTIONS = ("separability", "sweep", "pairwise", "basis", "basis_sweep", "benjamini_hochberg")

functions: Dict[str, Callable[..., Any]]  # the compiled functions, or stand-ins that raise ImportError
InputError: Any  # the extension's exception class, or a stand-in of the same name

try:
    from . import _core
except ImportError as error:  # not built (WAM_BUILD_PYTHON=OFF), not installed, or it failed to load
    _core = None
    _missing = f"{type(error).__name__}: {error}"

if _core is not None:
    InputError = _core.InputError
    InputError.__module__ = "wamsep"
    functions = {name: getattr(_core, name) for name in ANALYSIS_FUNCTIONS}
    doc = _core.__doc__
else:

    class InputError(OSError):  # type: ignore[no-redef]
        """A bad or unreadable input file (the CLI's exit 1); raised by the compiled extension."""

    InputError.__module__ = "wamsep"

    def _unavailable(name: str) -> Callable[..., Any]:
        def function(*args: Any, **kwargs: Any) -> Any:
            raise ImportError(
                f"wamsep.{name} needs the compiled extension wamsep._core, which is not in {Path(__file__).parent} "
                f"({_missing}): build it with `cmake -S . -B build && cmake --build build` (WAM_BUILD_PYTHON, "
                "needs Debian's pybind11-dev and python3-dev) and put build/python on PYTHONPATH, or install it with "
                "`cmake --install build --prefix PREFIX` (README.md, \"Python binding\")")

        function.__name__ = function.__qualname__ = name
        function.__doc__ = f"Unavailable: the compiled extension wamsep._core is missing ({_missing})."
        return function

    functions = {name: _unavailable(name) for name in ANALYSIS_FUNCTIONS}
    doc = "The compiled extension wamsep._core is missing: the analysis functions raise ImportError."


def available() -> bool:
    """True where the compiled extension (the analysis functions) is importable."""
    return _core is not None
