"""mpfluids: immiscible multiphase SPH and per-phase surface extraction.

Reproduces Wang et al., "A Unified Multiple-Phase Fluids Framework Using Asymmetric
Surface Extraction and the Modified Density Model", Symmetry 2019, 11(6), 745.
"""

from __future__ import annotations

__all__ = ["__version__"]


def __getattr__(name: str):
    # __version__ on first use: looking up the installed metadata costs every command's start-up
    # some tens of milliseconds, and only --version and the reports need it.
    if name == "__version__":
        from importlib.metadata import PackageNotFoundError, version

        try:
            value = version("mpfluids")
        except PackageNotFoundError:  # running from a source tree without install
            value = "0.0.0+unknown"
        globals()["__version__"] = value
        return value
    raise AttributeError(f"module 'mpfluids' has no attribute {name!r}")
