"""Parameters of the measure stage: every knob with its unit, range and help, in one place.

:class:`MeasureParams` feeds :func:`mpfluids.metrics.extraction.measure_extraction`, the
``mpfluids measure`` flags (field metadata ``cli``) and the ``measure:`` section of the
workflow config (keys and ranges checked by :meth:`MeasureParams.from_mapping`). The
metadata of each field is ``dict(unit=, help=, minimum=, maximum=, cli=)``, the shape of
the surface stage's ``ExtractParams``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, Mapping

from ..surface.params import range_text

__all__ = ["MeasureParams"]


def _knob(default, *, unit: str, help: str, minimum=None, maximum=None, cli: str):
    return field(default=default, metadata=dict(unit=unit, help=help, minimum=minimum, maximum=maximum, cli=cli))


@dataclass(frozen=True, kw_only=True)
class MeasureParams:
    """Knobs of the measures of one extraction (gap, overlap, free surface, volumes, smoothness)."""

    free_surface_margin: float = _knob(
        1.0, unit="support radii h", minimum=0.0, cli="--free-surface-margin",
        help="gap counted only deeper than this many support radii below the all-particle free surface")
    subsamples: int = _knob(
        4, unit="points per axis", minimum=1, maximum=16, cli="--subsamples",
        help="points per axis into which a grid sample's cube is split where its neighbours are claimed "
             "differently (gap and overlap resolved to spacing / subsamples)")
    contact_level: float = _knob(
        0.2, unit="1", minimum=0.0, maximum=1.0, cli="--contact-level",
        help="another phase's symmetric colour field above which a reference surface triangle belongs to "
             "the interface with that phase (interface areas)")
    normal_noise_samples: int = _knob(
        100_000, unit="vertices per mesh", minimum=1, cli="--normal-noise-samples",
        help="normal noise estimated from at most this many evenly spread vertices of each phase mesh "
             "(the local means still use every vertex): a fixed cost on meshes of millions of vertices")
    min_interface_area: float = _knob(
        1.0, unit="particle diameters squared d^2", minimum=0.0, cli="--min-interface-area",
        help="below this interface area a gap or overlap thickness is not given (NaN)")

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            kind = int if f.type in ("int", int) else float
            if kind is int and (isinstance(value, bool) or not float(value).is_integer()):
                raise ValueError(f"{f.name}: must be an integer, got {value!r}")
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"{f.name}: must be a finite number [{f.metadata['unit']}], got {value!r}")
            object.__setattr__(self, f.name, kind(value))
            lo, hi = f.metadata["minimum"], f.metadata["maximum"]
            if (lo is not None and value < lo) or (hi is not None and value > hi):
                unit = f.metadata["unit"]
                raise ValueError(f"{f.name}: {value!r} is out of range, must be {range_text(f)} [{unit}]")

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any] | None, *, where: str) -> "MeasureParams":
        """Parameters from a config section; unset keys keep their defaults.

        Parameters
        ----------
        mapping : mapping str -> number, or None
            E.g. the ``measure:`` section of a workflow config.
        where : str
            Where the mapping comes from (e.g. ``"config.yaml: measure"``), named in errors.

        Raises
        ------
        ValueError
            Naming ``where``, the bad key and the allowed keys, or the key and its range.
        """
        mapping = dict(mapping or {})
        allowed = [f.name for f in fields(cls)]
        unknown = sorted(k for k in mapping if k not in allowed)
        if unknown:
            raise ValueError(f"{where}: unknown key(s) {unknown}; allowed: {allowed}")
        try:
            return cls(**mapping)
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None

    @classmethod
    def describe(cls) -> dict:
        """Field name -> dict(default, unit, help, minimum, maximum, cli), for flags and schemas."""
        return {f.name: dict(default=f.default, **f.metadata) for f in fields(cls)}


