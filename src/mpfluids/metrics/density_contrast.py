"""Density across an interface with a density contrast (the paper's Figure 2).

A two-layer cubic lattice (spacing d, heavy phase below, light above, no boundary) is
evaluated with the standard SPH density (Eq. 3, rho_i = sum_j m_j W_ij) and the modified
density (Eq. 8, rho'_i = m_i sum_j W_ij) by :func:`mpfluids.sph.density.densities_both`.
The profile is the mean density of each lattice layer over the central columns (farther
than h + d from the side faces), so only the interface and the top and bottom free
surfaces perturb it; the measure of smearing is the largest relative deviation
|rho/rho0 - 1| of the layers within one support radius h of the interface.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..lattice import box_lattice
from ..sph.density import densities_both

__all__ = ["two_layer_lattice", "density_profile", "contrast_summary"]


def two_layer_lattice(*, n_lateral: int = 12, n_layers: int = 16, particle_diameter: float = 0.1):
    """Lattice at ((i, j, k) + 1/2) d; phase 0 (heavy) in the lower half, phase 1 (light) above.

    Parameters
    ----------
    n_lateral, n_layers : int
        Sites per lateral axis and layers.
    particle_diameter : float
        d, the lattice spacing [m].

    Returns
    -------
    positions : float64 ndarray, shape (n, 3)
        [m].
    phase : int32 ndarray, shape (n,)
    z_interface : float
        [m].
    """
    x = box_lattice((n_lateral, n_lateral, n_layers), particle_diameter)
    z_interface = 0.5 * n_layers * particle_diameter
    phase = (x[:, 2] > z_interface).astype(np.int32)
    return x, phase, z_interface


def density_profile(*, rest_density=(1000.0, 200.0), particle_diameter: float = 0.1, support_ratio: float = 2.0,
                    n_lateral: int = 12, n_layers: int = 16):
    """Layer-mean standard and modified density across the interface.

    Parameters
    ----------
    rest_density : (float, float)
        (heavy, light) [kg/m^3], default (1000, 200) as in the paper's Figure 2.
    particle_diameter : float
        d, the lattice spacing [m].
    support_ratio : float
        h / d [1].
    n_lateral, n_layers : int
        Lattice size (:func:`two_layer_lattice`).

    Returns
    -------
    pandas.DataFrame with columns layer, z [m], z_rel [d] (signed distance of the layer
    from the interface in particle diameters), phase, rest_density, modified, standard
    [kg/m^3], modified_error, standard_error [1] (rho / rho0 - 1).
    """
    d = particle_diameter
    h = support_ratio * d
    rest = np.asarray(rest_density, dtype=np.float64)
    x, phase, zi = two_layer_lattice(n_lateral=n_lateral, n_layers=n_layers, particle_diameter=d)
    mod, std = densities_both(x, phase, rest, particle_diameter=d, support_radius=h)
    lo, hi = h + d, n_lateral * d - h - d
    central = (x[:, 0] > lo) & (x[:, 0] < hi) & (x[:, 1] > lo) & (x[:, 1] < hi)
    layer = np.rint(x[:, 2] / d - 0.5).astype(int)
    rows = []
    for k in range(n_layers):
        sel = central & (layer == k)
        p = int(phase[sel][0])
        z = (k + 0.5) * d
        rm, rs = float(mod[sel].mean()), float(std[sel].mean())
        rows.append(dict(layer=k, z=z, z_rel=(z - zi) / d, phase=p, rest_density=rest[p], modified=rm, standard=rs,
                         modified_error=rm / rest[p] - 1.0, standard_error=rs / rest[p] - 1.0))
    return pd.DataFrame(rows)


def contrast_summary(profile, *, support_ratio: float = 2.0) -> dict:
    """Largest |rho/rho0 - 1| of the layers within h of the interface, per density model.

    Parameters
    ----------
    profile : pandas.DataFrame
        :func:`density_profile`.
    support_ratio : float
        h / d [1] of the profile.

    Returns
    -------
    dict
        modified_max_error, standard_max_error [1], density_ratio (heavy / light) [1].
    """
    near = profile[np.abs(profile["z_rel"]) < support_ratio]
    rest = profile["rest_density"]
    return dict(modified_max_error=float(np.abs(near["modified_error"]).max()),
                standard_max_error=float(np.abs(near["standard_error"]).max()),
                density_ratio=float(rest.max() / rest.min()))
