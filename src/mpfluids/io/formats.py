"""The formats and the particle quantities the files carry, by name, without their readers.

Standard library only: the command line lists them as choices before anything is read.
"""

from __future__ import annotations

__all__ = ["MESH_FORMATS", "PARTICLE_ATTRIBUTES"]

#: Mesh file formats :func:`mpfluids.io.mesh.write_mesh` writes (the file suffix).
MESH_FORMATS = ("ply", "vtk", "vtp", "obj")

#: Particle quantities that can be interpolated onto mesh vertices, and the
#: :class:`~mpfluids.io.frame.ParticleFrame` field holding each.
PARTICLE_ATTRIBUTES = {"velocity": "velocities", "density": "density", "pressure": "pressure"}
