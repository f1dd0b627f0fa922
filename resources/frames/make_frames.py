"""Regenerate the realistic test frames: small runs of this project's own paper scenes.

    python resources/frames/make_frames.py [NAME ...]   # all frames, or the ones named

Each output is one H5Part frame (the mpfluids layout, with the scene and its container)
of a scaled paper scene at a moment with liquid-liquid interfaces, a free surface and
some splash: the two-phase dam break while the phases mix, the three-phase cylinder
while the column collapses, and the dam break as its columns meet (a thin sheet thrown up
between them and droplets breaking off it). The surface tests use them beside the lattices.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import h5py

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
#: name: (scene file, scale, time of the frame [s])
FRAMES = {
    "dam_break_2phase": ("config/scenes/dam_break_2phase.yaml", 0.02, 1.5),
    "cylinder_3phase": ("config/scenes/cylinder_3phase.yaml", 0.1, 1.0),
    "dam_break_2phase_sheet": ("config/scenes/dam_break_2phase.yaml", 0.04, 0.9),
}


def keep_one_frame(src: Path, dst: Path, time: float) -> None:
    """Copy the root attributes, the boundary and the frame at ``time`` into ``dst`` as Step#0."""
    with h5py.File(src, "r") as f, h5py.File(dst, "w") as g:
        for k, v in f.attrs.items():
            g.attrs[k] = v
        steps = sorted((k for k in f if k.startswith("Step#")), key=lambda k: int(k[5:]))
        step = min(steps, key=lambda k: abs(float(f[k].attrs["TimeValue"]) - time))
        f.copy(f[step], g, name="Step#0")
        if "Boundary" in f:
            f.copy(f["Boundary"], g, name="Boundary")


def main(names=()) -> int:
    unknown = sorted(set(names) - set(FRAMES))
    if unknown:
        print(f"unknown frame(s) {unknown}; known: {sorted(FRAMES)}", file=sys.stderr)
        return 2
    for name, (scene, scale, time) in FRAMES.items():
        if names and name not in names:
            continue
        with tempfile.TemporaryDirectory() as tmp:
            run = Path(tmp) / f"{name}.h5"
            subprocess.run([sys.executable, "-m", "mpfluids.cli", "simulate", str(ROOT / scene), "--scale",
                            str(scale), "--end", str(time), "--out", str(run), "--quiet"], check=True)
            keep_one_frame(run, HERE / f"{name}.h5", time)
        print(f"{name}: {HERE / (name + '.h5')}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
