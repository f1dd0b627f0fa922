"""Default iso values of the per-phase methods (``symmetric``, ``anisotropic``).

The stored values (:data:`ISO_SYMMETRIC`, :data:`ISO_ANISOTROPIC`, the floor
:data:`ISO_FLOOR`) and how they were obtained are in :mod:`mpfluids.surface.calibration`;
:func:`default_iso` returns them at the reference setting and reruns the calibration
(cached) for any other.
"""

from __future__ import annotations

import functools
import math

from .calibration import ISO_ANISOTROPIC, ISO_FLOOR, ISO_SYMMETRIC, calibrate_iso
from .params import CELL_FRACTION, ExtractParams

__all__ = ["ISO_FLOOR", "ISO_SYMMETRIC", "ISO_ANISOTROPIC", "default_iso"]

_DEFAULTS = ExtractParams()
#: The anisotropy parameters the stored ISO_ANISOTROPIC holds for (k_s: its default, G = I/h in the bulk).
_ANISO_DEFAULTS = dict(lambda_=_DEFAULTS.lambda_, k_r=_DEFAULTS.k_r, k_n=_DEFAULTS.k_n, n_eps=_DEFAULTS.n_eps)


@functools.lru_cache(maxsize=32)
def _calibrated_iso(method: str, ratio: float, cell_fraction: float, aniso: tuple) -> float:
    return calibrate_iso(method, support_ratio=ratio, cell_fraction=cell_fraction, **dict(aniso))


def default_iso(method: str, *, particle_diameter: float, support_radius: float, cell_size: float | None = None,
                **aniso) -> float:
    """The calibrated iso value of a per-phase method.

    Parameters
    ----------
    method : {"symmetric", "anisotropic"}
    particle_diameter : float
        d [m], positive.
    support_radius : float
        h [m], positive.
    cell_size : float, optional
        Grid spacing [m]; default d times ``CELL_FRACTION`` (d/4).
    **aniso
        lambda_, k_r, k_s [1/m^2], k_n, n_eps of ``anisotropic`` (others are ignored); k_s
        absent or None: its default.

    Returns
    -------
    float [1]. The stored constants hold for h = 2d, cell size d/4 and the default
    anisotropy parameters; for any other combination the calibration is rerun (a few
    seconds, cached).
    """
    ratio = float(support_radius) / float(particle_diameter)
    cell_fraction = (CELL_FRACTION if cell_size is None else float(cell_size) / float(particle_diameter))
    k_s = aniso.get("k_s")
    aniso = {k: v for k, v in aniso.items() if k in _ANISO_DEFAULTS}
    if k_s is not None:
        # The calibration lattice has d = 1: pass k_s in units of 1/d^2.
        aniso["k_s"] = float(k_s) * float(particle_diameter) ** 2
    reference = math.isclose(ratio, 2.0, rel_tol=1e-9) and math.isclose(cell_fraction, CELL_FRACTION, rel_tol=1e-9)
    if method == "symmetric" and reference:
        return ISO_SYMMETRIC
    if method == "anisotropic" and reference and k_s is None and all(
            aniso.get(k, v) == v for k, v in _ANISO_DEFAULTS.items()):
        return ISO_ANISOTROPIC
    if method not in ("symmetric", "anisotropic"):
        raise ValueError(f"only the per-phase methods have an iso value, got method={method!r}")
    key = tuple(sorted({**_ANISO_DEFAULTS, **aniso}.items())) if method == "anisotropic" else ()
    # (k_s is None in the key's absence: the calibration then uses its own default_k_s.)
    return _calibrated_iso(method, ratio, cell_fraction, key)
