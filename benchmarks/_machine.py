"""Machine, thread and package facts stored with every benchmark result (from :mod:`mpfluids.report.machine`)."""

from __future__ import annotations

from mpfluids.report.machine import BENCHMARK_PACKAGES, machine_info as _machine_info, package_versions


def machine_info() -> dict:
    """Machine facts for a benchmark result.

    Returns
    -------
    dict
        :func:`mpfluids.report.machine.machine_info` and, under ``packages``, the versions
        of :data:`~mpfluids.report.machine.BENCHMARK_PACKAGES`.
    """
    return {**_machine_info(), "packages": package_versions(BENCHMARK_PACKAGES)}
