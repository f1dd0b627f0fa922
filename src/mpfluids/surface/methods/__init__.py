"""The surface methods, one module per paper.

- :mod:`.mueller2003`: Mueller, Charypar & Gross 2003, the symmetric colour field (Eq. 22).
- :mod:`.yu_turk2013`: Yu & Turk 2013, anisotropic kernels per phase (Eqs. 24 to 32).
- :mod:`.wang2019`: Wang et al. 2019, all-phase anisotropic kernels (Eqs. 33 to 36) and the
  binary-tree signed colour field (section 6.2).

Each module provides ``kernels(positions, phase, p)`` (the kernel data of
:mod:`mpfluids.surface.splat` for the resolved parameters ``p``) and ``fields(grid, phase,
kernels, volumes, n_phases, p, stats)`` (one implicit function per phase, positive
inside); :data:`mpfluids.surface.METHODS` registers them.
"""
