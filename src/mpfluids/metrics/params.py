"""Parameters of the measure stage: every knob with its unit, range and help, in one place.

:class:`MeasureParams` feeds :func:`mpfluids.metrics.extraction.measure_extraction`, the
``mpfluids measure`` flags and the ``measure:`` section of the workflow config (keys and
ranges checked by :meth:`MeasureParams.from_mapping`); each field is a
:func:`mpfluids.params.spec`, as those of the surface stage's ``ExtractParams``.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..params import Params, spec

__all__ = ["MeasureParams"]


@dataclass(frozen=True, kw_only=True)
class MeasureParams(Params):
    """Knobs of the measures of one extraction (gap, overlap, free surface, volumes, smoothness)."""

    free_surface_margin: float = spec(
        1.0, unit="support radii h", ge=0.0,
        help="gap counted only deeper than this many support radii below the all-particle free surface")
    subsamples: int = spec(
        4, unit="points per axis", ge=1, le=16,
        help="points per axis into which a grid sample's cube is split where its neighbours are claimed "
             "differently (gap and overlap resolved to spacing / subsamples)")
    contact_level: float = spec(
        0.2, unit="1", ge=0.0, le=1.0,
        help="another phase's symmetric colour field above which a reference surface triangle belongs to "
             "the interface with that phase (interface areas)")
    normal_noise_samples: int = spec(
        100_000, unit="vertices per mesh", ge=1,
        help="normal noise estimated from at most this many evenly spread vertices of each phase mesh "
             "(the local means still use every vertex): a fixed cost on meshes of millions of vertices")
    min_interface_area: float = spec(
        1.0, unit="particle diameters squared d^2", ge=0.0,
        help="below this interface area a gap or overlap thickness is not given (NaN)")
