"""H5Part particle frames (one HDF5 file per run), readable by ParaView's H5Part reader.

Layout::

    /                      attrs: particle_diameter [m], support_radius [m],
                                  rest_density [kg/m^3] (one per phase), phase_names,
                                  phase_colors (n_phases, 3), scene (YAML text),
                                  mpfluids_version, format = "H5Part/mpfluids-1"
    /Step#K                attrs: TimeValue [s]; from mpfluids' simulator also Steps (time
                                  steps taken up to this frame) and MaxDensityError (the
                                  largest compression max_i rho_i/rho0_i - 1 of the states of the steps
                                  since the previous frame, this one included);
                                  1-D datasets of equal length:
                                  x y z [m], vx vy vz [m/s], phase (int32),
                                  density [kg/m^3] (the density the solver used),
                                  pressure [Pa], id (int64, stable particle identity)
    /Boundary              x y z [m], volume [m^3] (static boundary particles)

A particle file from another tool needs only ``Step#0`` with ``x y z phase`` and the root
attributes ``particle_diameter``, ``support_radius``, ``rest_density``.
"""

from __future__ import annotations

import contextlib
import re
import shutil
from pathlib import Path

import h5py
import numpy as np
import yaml

from ..containers import make_container
from .atomic import atomic_file
from .frame import ParticleFileError, ParticleFrame

__all__ = ["FrameWriter", "read_frame", "frame_count", "frame_times",
           "read_boundary", "read_container"]

_STEP = re.compile(r"^Step#(\d+)$")
FORMAT = "H5Part/mpfluids-1"


def _steps(f: h5py.File) -> list[int]:
    return sorted(int(m.group(1)) for k in f.keys() if (m := _STEP.match(k)))


def frame_count(path) -> int:
    """Number of frames (``Step#K`` groups) in the H5Part file at ``path`` (str or Path)."""
    with h5py.File(path, "r") as f:
        return len(_steps(f))


def frame_times(path) -> np.ndarray:
    """``TimeValue`` [s] of every frame of the H5Part file at ``path``, float64 (n_frames,), in step order."""
    with h5py.File(path, "r") as f:
        return np.array([float(f[f"Step#{k}"].attrs.get("TimeValue", 0.0)) for k in _steps(f)])


def read_frame(path, frame: int | None = None) -> ParticleFrame:
    """Read one frame of an H5Part file (ours or another tool's, see the module docstring).

    Parameters
    ----------
    path : str or Path
    frame : int, optional
        Frame index; None (the last) or negative counts from the end.

    Returns
    -------
    ParticleFrame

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
        step = f"Step#{steps[frame]}"
        try:
            pos = np.stack([g["x"][...], g["y"][...], g["z"][...]], axis=1).astype(np.float64)
            raw_phase = g["phase"][...]
            rest = np.atleast_1d(np.asarray(f.attrs["rest_density"], dtype=np.float64))
        except (TypeError, ValueError) as exc:
            raise ParticleFileError(f"{path}: {step}: x, y, z, phase and rest_density must be numeric ({exc})") from None
        bad = ~np.isfinite(pos).all(axis=1)
        if bad.any():
            i = int(np.argmax(bad))
            raise ParticleFileError(f"{path}: {step}: {int(bad.sum())} particles have non-finite positions "
                                    f"(first: index {i}, {pos[i].tolist()})")
        if raw_phase.size and not np.all(raw_phase == np.round(raw_phase)):
            raise ParticleFileError(f"{path}: {step}/phase: phase indices must be integers")
        phase = raw_phase.astype(np.int64)
        if rest.size == 0 or not np.all(np.isfinite(rest) & (rest > 0)):
            raise ParticleFileError(f"{path}: root attribute 'rest_density' must list one positive density per phase, "
                                    f"got {rest.tolist()}")
        out_of_range = (phase < 0) | (phase >= rest.shape[0])
        if out_of_range.any():
            i = int(np.argmax(out_of_range))
            raise ParticleFileError(f"{path}: {step}/phase: index {int(phase[i])} at particle {i} is outside the phase "
                                    f"list 0..{rest.shape[0] - 1} (rest_density has {rest.shape[0]} entries)")
        phase = phase.astype(np.int32)
        for key in ("particle_diameter", "support_radius"):
            val = np.asarray(f.attrs[key]).ravel()
            if val.size != 1 or not np.isfinite(val[0]) or val[0] <= 0:
                raise ParticleFileError(f"{path}: root attribute '{key}' must be one positive number, got {val.tolist()}")
        if not float(f.attrs["support_radius"]) > float(f.attrs["particle_diameter"]):
            raise ParticleFileError(f"{path}: root attribute 'support_radius' ({float(f.attrs['support_radius']):g}) must "
                                    f"exceed 'particle_diameter' ({float(f.attrs['particle_diameter']):g})")
        names = f.attrs.get("phase_names")
        names = [n.decode() if isinstance(n, bytes) else str(n) for n in names] if names is not None else \
            [f"phase_{k}" for k in range(rest.shape[0])]
        colours = f.attrs.get("phase_colors")
        colours = np.asarray(colours, dtype=np.float64) if colours is not None else None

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
            phase_names=names, phase_colours=colours,
            velocities=opt("vx", "vy", "vz"), density=opt("density"), pressure=opt("pressure"), ids=opt("id"),
            steps=int(g.attrs["Steps"]) if "Steps" in g.attrs else None,
            max_density_error=float(g.attrs["MaxDensityError"]) if "MaxDensityError" in g.attrs else None,
        )


def read_boundary(path):
    """Boundary particle positions (n, 3) [m] and volumes (n,) [m^3], or (None, None)."""
    with h5py.File(path, "r") as f:
        if "Boundary" not in f:
            return None, None
        g = f["Boundary"]
        return np.stack([g["x"][...], g["y"][...], g["z"][...]], axis=1), g["volume"][...]


def read_container(path):
    """The container of the scene stored in a file written by ``mpfluids simulate``.

    Returns
    -------
    mpfluids.containers.Box, Cylinder or Goblet, or None
        None for a particle file without a ``scene`` attribute (another tool's file).
    """
    with h5py.File(path, "r") as f:
        text = f.attrs.get("scene")
    if text is None:
        return None
    if isinstance(text, bytes):
        text = text.decode()
    return make_container(yaml.safe_load(text)["container"])


@contextlib.contextmanager
def _atomic_h5(path: Path):
    """An HDF5 file opened for writing under a temporary name, renamed to ``path`` when complete."""
    with atomic_file(path) as tmp, h5py.File(tmp, "w") as f:
        yield f


class FrameWriter:
    """Write frames so that a run killed at any moment leaves a readable file.

    While a run is going, each frame is its own HDF5 file ``FRAMES.h5.parts/step_K.h5``
    (written under a temporary name, then renamed), and ``FRAMES.h5`` is a small index
    whose ``Step#K`` groups are external links to them, itself rewritten to a temporary
    name and renamed after every frame. Readers (h5py, ParaView) follow the links, so the
    index always holds every frame completed before a kill. :meth:`finalize` copies the
    frames into one self-contained ``FRAMES.h5`` (again atomically) and removes the parts.

    Parameters
    ----------
    path : path of the H5Part file
    attrs : dict, root attributes (see the module docstring)
    boundary_positions, boundary_volumes : arrays (nb, 3), (nb,), optional
    resume_frames : int, optional
        Continue an interrupted run: keep parts 0 .. resume_frames - 1 and append after them.
    """

    def __init__(self, path, *, attrs: dict, boundary_positions=None, boundary_volumes=None,
                 resume_frames: int | None = None):
        self.path = Path(path)
        self.parts = self.path.with_name(self.path.name + ".parts")
        self.attrs = dict(attrs)
        if resume_frames is None:
            if self.parts.exists():
                shutil.rmtree(self.parts)
            self.parts.mkdir(parents=True)
            self._next = 0
            with _atomic_h5(self.parts / "boundary.h5") as f:
                g = f.create_group("Boundary")
                if boundary_positions is not None:
                    for axis, name in enumerate("xyz"):
                        g.create_dataset(name, data=np.ascontiguousarray(boundary_positions[:, axis]))
                    g.create_dataset("volume", data=boundary_volumes)
        else:
            if not (self.parts / "boundary.h5").exists():
                raise ParticleFileError(f"{self.path}: no interrupted run to resume ({self.parts} is missing)")
            self._next = int(resume_frames)
            for stale in self.parts.glob("step_*.h5"):  # frames past the checkpoint are rewritten
                if int(stale.name.split("_")[1].split(".")[0]) >= self._next:
                    stale.unlink()
            for stale in self.parts.glob(".*.part.h5"):  # a write the kill interrupted
                stale.unlink()
        self._write_index()

    @property
    def frames_written(self) -> int:
        return self._next

    def _part(self, k: int) -> Path:
        return self.parts / f"step_{k:06d}.h5"

    def _write_index(self):
        with _atomic_h5(self.path) as f:
            for k, v in self.attrs.items():
                f.attrs[k] = v
            f.attrs["format"] = FORMAT
            rel = self.parts.name
            f["Boundary"] = h5py.ExternalLink(f"{rel}/boundary.h5", "/Boundary")
            for k in range(self._next):
                f[f"Step#{k}"] = h5py.ExternalLink(f"{rel}/{self._part(k).name}", f"/Step#{k}")

    def write(self, time: float, fields: dict, attrs: dict | None = None) -> int:
        """Write one frame (atomically) and add it to the index.

        Parameters
        ----------
        time : float
            Frame time [s] (``TimeValue``).
        fields : dict of str to ndarray, each shape (n,)
            Datasets by name (see the module docstring).
        attrs : dict of str to scalar, optional
            More attributes of the frame's group (the simulator's ``Steps`` and ``MaxDensityError``).

        Returns
        -------
        int
            The frame's index K.
        """
        k = self._next
        with _atomic_h5(self._part(k)) as f:
            g = f.create_group(f"Step#{k}")
            g.attrs["TimeValue"] = float(time)
            for key, value in (attrs or {}).items():
                g.attrs[key] = value
            for name, arr in fields.items():
                g.create_dataset(name, data=arr)
        self._next += 1
        self._write_index()
        return k

    def finalize(self):
        """Copy every frame into one self-contained file (atomically) and remove the parts."""
        with _atomic_h5(self.path) as dst:
            with h5py.File(self.path, "r") as src:  # closed before the copy replaces it
                for k, v in src.attrs.items():
                    dst.attrs[k] = v
                for name in ["Boundary"] + [f"Step#{k}" for k in range(self._next)]:
                    src.copy(src[name], dst, name=name)  # follows the external link: copies the data
        shutil.rmtree(self.parts)

    def close(self):
        """Nothing to release (every write closes its file); for ``with`` blocks."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
