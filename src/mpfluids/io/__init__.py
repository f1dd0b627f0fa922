"""Files in and out, one module per kind.

- :mod:`.frame`: the in-memory particle frame and its error type.
- :mod:`.h5part`: our H5Part frame files (simulation output, read back by every stage).
- :mod:`.particles`: other simulators' particle files for ``mpfluids extract``: VTK legacy,
  VTK XML (.vtu, .vtp), PLY point clouds, Houdini/partio BGEO.
- :mod:`.mesh`: meshes as PLY, VTK, VTP and OBJ.
- :mod:`.usd`: every phase and frame in one USD file.
- :mod:`.fields`: the per-phase implicit functions (npz) ``mpfluids measure`` reads.
- :mod:`.ply`: PLY headers, for the mesh and the particle readers.
- :mod:`.atomic`: writing under a temporary name and renaming when complete.
- :mod:`.formats`: the mesh formats and particle attributes by name (the CLI's choices).
"""
