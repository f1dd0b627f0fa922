"""Machine, system and package facts, stored with every benchmark result and printed in the report."""

from __future__ import annotations

import os
import platform
from importlib import metadata

__all__ = ["machine_info", "package_versions", "REPORT_PACKAGES", "BENCHMARK_PACKAGES"]

#: Packages whose versions the report lists.
REPORT_PACKAGES = ("mpfluids", "numpy", "numba", "scipy", "scikit-image", "h5py", "xarray", "h5netcdf", "pandas",
                   "pyvista", "vtk", "matplotlib", "snakemake")
#: Packages whose versions a benchmark result stores (ours and the peers it is compared with).
BENCHMARK_PACKAGES = ("mpfluids", "numpy", "numba", "scikit-image", "pySPlisHSPlasH", "pysplashsurf")


def _proc_field(path: str, key: str) -> str | None:
    """The value of the first ``key: value`` line of a /proc file, or None."""
    try:
        with open(path) as f:
            for line in f:
                if line.startswith(key):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return None


def machine_info() -> dict:
    """This machine's CPU, cores, memory, system and Python.

    Returns
    -------
    dict
        ``cpu`` (model name), ``cores`` (logical CPUs), ``memory_mb`` (total memory [MiB],
        None where unknown), ``os`` (system and release), ``python`` (version).
    """
    cpu = _proc_field("/proc/cpuinfo", "model name") or platform.processor() or platform.machine()
    mem = _proc_field("/proc/meminfo", "MemTotal")
    return dict(cpu=cpu, cores=os.cpu_count(), memory_mb=int(mem.split()[0]) // 1024 if mem else None,
                os=f"{platform.system()} {platform.release()}", python=platform.python_version())


def package_versions(names=REPORT_PACKAGES) -> dict:
    """Installed version of each package.

    Parameters
    ----------
    names : iterable of str
        Distribution names.

    Returns
    -------
    dict
        Name -> version string, None where not installed.
    """
    out = {}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out
