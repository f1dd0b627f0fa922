"""mpfluids: immiscible multiphase SPH and per-phase surface extraction.

Reproduces Wang et al., "A Unified Multiple-Phase Fluids Framework Using Asymmetric
Surface Extraction and the Modified Density Model", Symmetry 2019, 11(6), 745.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("mpfluids")
except PackageNotFoundError:  # running from a source tree without install
    __version__ = "0.0.0+unknown"
