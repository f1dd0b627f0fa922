"""Stage ``simulate``: a scene -> an H5Part file of frames that survives interruption.

The simulation itself (:class:`mpfluids.sph.simulate.Simulator`) takes and returns arrays;
this stage commits every frame atomically with a checkpoint of the state beside it, so a
run killed at any moment (SIGKILL too) keeps every completed frame and ``resume=True``
continues from the last one, writing the same bits an uninterrupted run would.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ..startup import Helpers, is_cached, mark_cached, start as start_compiling
from ..io.atomic import atomic_file
from ..io.h5part import FrameWriter
from ..parallel import PARALLEL_MIN_PARTICLES
from ..scene import Scene
from ..sph.simulate import Simulator

__all__ = ["simulate_to_file", "checkpoint_path"]


def checkpoint_path(out) -> Path:
    """Where the checkpoint of a run writing ``out`` lives (beside its frame parts).

    Parameters
    ----------
    out : str or Path
        The run's H5Part file.

    Returns
    -------
    Path
        ``OUT.parts/checkpoint.npz``.
    """
    out = Path(out)
    return out.with_name(out.name + ".parts") / "checkpoint.npz"


def simulate_kernels(sim: Simulator) -> str:
    """The name of the kernels a run like ``sim``'s compiles (its solver, and whether its
    passes run serial or prange at its particle count): a manifest of mpfluids.startup."""
    size = "parallel" if sim.n >= PARALLEL_MIN_PARTICLES else "serial"
    return f"simulate-{'dfsph' if sim.dfsph else 'wcsph'}-{size}"


def _kernel_sources() -> list:
    root = Path(__file__).resolve().parents[1]
    return [*sorted(root.glob("*.py")), *sorted((root / "sph").glob("*.py"))]


def _save_checkpoint(sim: Simulator, path: Path):
    with atomic_file(path) as tmp:
        np.savez(tmp, **sim.checkpoint_state())


def simulate_to_file(scene: Scene, out, *, density_model: str | None = None, resume: bool = False,
                     progress: bool = False, end_time: float | None = None):
    """Run a scene into an H5Part file that survives interruption.

    Every frame is committed atomically with a checkpoint of the state (see
    :class:`mpfluids.io.h5part.FrameWriter`); ``resume=True`` continues an interrupted
    run from its last complete frame, writing the same bits an uninterrupted run would;
    with no checkpoint (never started, or finished) it starts from t = 0 and says so on
    stderr and in ``RunStats.note``.
    On success the frames are gathered into one self-contained file. On failure (a
    :class:`SimulationError`, a kill) every frame completed before it stays readable.

    Parameters
    ----------
    scene : Scene
    out : str or Path
        The H5Part file to write.
    density_model : {"modified", "standard"}, optional, keyword-only
        Overrides the scene's.
    resume : bool, optional, keyword-only
        Continue from the checkpoint beside ``out`` if there is one.
    progress : bool, optional, keyword-only
        A progress bar on stderr.
    end_time : float, optional, keyword-only
        Stop at this time [s] (default the scene's).

    Returns
    -------
    sim : Simulator
        At the end state.
    stats : RunStats
        Counters of this run (and ``note``).
    """
    sim = Simulator(scene, density_model=density_model)
    # On a cold cache the spare cores compile the step's kernels ahead (mpfluids.startup).
    kernels = simulate_kernels(sim)
    cold = not is_cached(kernels, _kernel_sources())
    helpers = start_compiling(kernels) if cold else Helpers([])
    ckpt = checkpoint_path(out)
    note = ""
    if resume and not ckpt.exists():  # never started, or finished (a finished run keeps none)
        note = f"no checkpoint in {ckpt.parent}: starting from t = 0"
        print(f"{out}: {note}", file=sys.stderr)
        resume = False
    if resume:
        with np.load(ckpt) as state:
            sim.restore_state(state, source=str(ckpt))
        writer = FrameWriter(out, attrs=sim.file_attributes(), resume_frames=sim.next_frame)
    else:
        writer = FrameWriter(out, attrs=sim.file_attributes(), boundary_positions=sim.boundary.positions,
                             boundary_volumes=sim.boundary.volumes)

    def on_frame(s, k):
        _save_checkpoint(s, ckpt)
        nonlocal cold
        if cold and s.step_count > 0:  # every kernel of a step has run: cached
            helpers.stop()
            mark_cached(kernels)
            cold = False

    try:
        stats = sim.run(writer, end_time=end_time, progress=progress, on_frame=on_frame)
    finally:
        helpers.stop()
    writer.finalize()
    stats.note = note
    return sim, stats
