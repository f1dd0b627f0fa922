"""H5Part particle frames (one HDF5 file per run), readable by ParaView's H5Part reader.

Layout::

    /                      attrs: particle_diameter [m], support_radius [m],
                                  rest_density [kg/m^3] (one per phase), phase_names,
                                  phase_colors (n_phases, 3), scene (YAML text),
                                  mpfluids_version, format = "H5Part/mpfluids-1"
    /Step#K                attrs: TimeValue [s]; 1-D datasets of equal length:
                                  x y z [m], vx vy vz [m/s], phase (int32),
                                  density [kg/m^3] (the density the solver used),
                                  pressure [Pa], id (int64, stable particle identity)
    /Boundary              x y z [m], volume [m^3] (static boundary particles)

A particle file from another tool needs only ``Step#0`` with ``x y z phase`` and the root
attributes ``particle_diameter``, ``support_radius``, ``rest_density``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

__all__ = ["ParticleFrame", "FrameWriter", "read_frame", "frame_count", "frame_times", "read_boundary"]

_STEP = re.compile(r"^Step#(\d+)$")
FORMAT = "H5Part/mpfluids-1"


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
    phase_colors : ndarray, shape (n_phases, 3), RGB in [0, 1]
    velocities, density, pressure : ndarray or None (absent in foreign particle files)
    """

    positions: np.ndarray
    phase: np.ndarray
    rest_density: np.ndarray
    particle_diameter: float
    support_radius: float
    time: float = 0.0
    phase_names: list | None = None
    phase_colors: np.ndarray | None = None
    velocities: np.ndarray | None = None
    density: np.ndarray | None = None
    pressure: np.ndarray | None = None
    ids: np.ndarray | None = None

    @property
    def n_phases(self) -> int:
        return int(self.rest_density.shape[0])


def _steps(f: h5py.File) -> list[int]:
    return sorted(int(m.group(1)) for k in f.keys() if (m := _STEP.match(k)))


def frame_count(path) -> int:
    """Number of ``Step#K`` groups in the file."""
    with h5py.File(path, "r") as f:
        return len(_steps(f))


def frame_times(path) -> np.ndarray:
    """``TimeValue`` of every step, in step order [s]."""
    with h5py.File(path, "r") as f:
        return np.array([float(f[f"Step#{k}"].attrs.get("TimeValue", 0.0)) for k in _steps(f)])


def read_frame(path, frame: int | None = None) -> ParticleFrame:
    """Read one frame; ``frame=None`` or a negative index counts from the end.

    Raises
    ------
    ParticleFileError
        Naming the file and the missing or malformed item.
    """
    path = Path(path)
    try:
        f = h5py.File(path, "r")
    except (OSError, FileNotFoundError) as exc:
        raise ParticleFileError(f"{path}: cannot open as HDF5 ({exc})") from None
    with f:
        steps = _steps(f)
        if not steps:
            raise ParticleFileError(f"{path}: no 'Step#K' group; an H5Part file needs at least Step#0")
        if frame is None:
            frame = -1
        if frame < 0:
            frame += len(steps)
        if not 0 <= frame < len(steps):
            raise ParticleFileError(f"{path}: frame {frame} out of range, the file has {len(steps)} frames (0..{len(steps) - 1})")
        g = f[f"Step#{steps[frame]}"]
        for key in ("particle_diameter", "support_radius", "rest_density"):
            if key not in f.attrs:
                raise ParticleFileError(f"{path}: root attribute '{key}' is missing")
        for key in ("x", "y", "z", "phase"):
            if key not in g:
                raise ParticleFileError(f"{path}: dataset 'Step#{steps[frame]}/{key}' is missing")
        n = g["x"].shape[0]
        for key in ("y", "z", "phase"):
            if g[key].shape != (n,):
                raise ParticleFileError(
                    f"{path}: dataset 'Step#{steps[frame]}/{key}' has shape {g[key].shape}, expected ({n},) like 'x'")
        pos = np.stack([g["x"][...], g["y"][...], g["z"][...]], axis=1).astype(np.float64)
        phase = g["phase"][...].astype(np.int32)
        rest = np.atleast_1d(np.asarray(f.attrs["rest_density"], dtype=np.float64))
        names = f.attrs.get("phase_names")
        names = [n.decode() if isinstance(n, bytes) else str(n) for n in names] if names is not None else \
            [f"phase_{k}" for k in range(rest.shape[0])]
        colors = f.attrs.get("phase_colors")
        colors = np.asarray(colors, dtype=np.float64) if colors is not None else None

        def opt(*keys):
            if all(k in g for k in keys):
                arrs = [g[k][...] for k in keys]
                return np.stack(arrs, axis=1) if len(arrs) > 1 else arrs[0]
            return None

        return ParticleFrame(
            positions=pos, phase=phase, rest_density=rest,
            particle_diameter=float(f.attrs["particle_diameter"]),
            support_radius=float(f.attrs["support_radius"]),
            time=float(g.attrs.get("TimeValue", 0.0)),
            phase_names=names, phase_colors=colors,
            velocities=opt("vx", "vy", "vz"), density=opt("density"), pressure=opt("pressure"), ids=opt("id"),
        )


def read_boundary(path):
    """Boundary particle positions (n, 3) [m] and volumes (n,) [m^3], or (None, None)."""
    with h5py.File(path, "r") as f:
        if "Boundary" not in f:
            return None, None
        g = f["Boundary"]
        return np.stack([g["x"][...], g["y"][...], g["z"][...]], axis=1), g["volume"][...]


class FrameWriter:
    """Append frames to an H5Part file; each frame is flushed when written."""

    def __init__(self, path, *, attrs: dict, boundary_positions=None, boundary_volumes=None, mode: str = "w"):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = h5py.File(self.path, mode)
        if mode == "w":
            for k, v in attrs.items():
                self._f.attrs[k] = v
            self._f.attrs["format"] = FORMAT
            if boundary_positions is not None:
                g = self._f.create_group("Boundary")
                for axis, name in enumerate("xyz"):
                    g.create_dataset(name, data=np.ascontiguousarray(boundary_positions[:, axis]))
                g.create_dataset("volume", data=boundary_volumes)
        self._next = len(_steps(self._f))

    @property
    def frames_written(self) -> int:
        return self._next

    def write(self, time: float, fields: dict) -> int:
        """Write one frame of 1-D ``fields`` (names as in the module docstring); returns its index."""
        g = self._f.create_group(f"Step#{self._next}")
        g.attrs["TimeValue"] = float(time)
        for name, arr in fields.items():
            g.create_dataset(name, data=arr)
        self._f.flush()
        self._next += 1
        return self._next - 1

    def close(self):
        if self._f:
            self._f.close()
            self._f = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
