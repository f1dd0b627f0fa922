"""One frame of particles and the error of unreadable particle files, whatever the format.

Kept apart from :mod:`mpfluids.io.h5part` (which re-exports both) so that the readers of
foreign formats (:mod:`mpfluids.io.particles`) and ``mpfluids extract`` on them do not
import h5py.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ParticleFrame", "ParticleFileError"]


class ParticleFileError(ValueError):
    """A particle file that cannot be read; the message names the file and the item."""


@dataclass
class ParticleFrame:
    """One frame of particles.

    Attributes
    ----------
    positions : ndarray, shape (n, 3), float64 [m]
    phase : ndarray, shape (n,), int32, index into ``rest_density``
    rest_density : ndarray, shape (n_phases,) [kg/m^3]
    particle_diameter, support_radius : float [m]
    time : float [s]
    phase_names : list of str
    phase_colours : ndarray, shape (n_phases, 3), RGB in [0, 1]
    velocities, density, pressure : ndarray or None (absent in foreign particle files)
    steps : int or None
        Time steps the simulator took up to this frame (mpfluids' own files only).
    max_density_error : float or None
        The largest compression max_i rho_i/rho0_i - 1 of every time step since the previous
        frame, this one included (mpfluids' own files only; frames sample it).
    """

    positions: np.ndarray
    phase: np.ndarray
    rest_density: np.ndarray
    particle_diameter: float
    support_radius: float
    time: float = 0.0
    phase_names: list | None = None
    phase_colours: np.ndarray | None = None
    velocities: np.ndarray | None = None
    density: np.ndarray | None = None
    pressure: np.ndarray | None = None
    ids: np.ndarray | None = None
    steps: int | None = None
    max_density_error: float | None = None

    @property
    def n_phases(self) -> int:
        return int(self.rest_density.shape[0])
