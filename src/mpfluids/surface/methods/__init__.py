"""The surface methods, one module per paper.

- :mod:`.mueller2003`: Mueller, Charypar & Gross 2003, the symmetric colour field (Eq. 22).
- :mod:`.yu_turk2013`: Yu & Turk 2013, anisotropic kernels per phase (Eqs. 24 to 32).
- :mod:`.wang2019`: Wang et al. 2019, all-phase anisotropic kernels (Eqs. 33 to 36) and the
  binary-tree signed colour field (section 6.2).
- :mod:`.partition`: this project's method (no paper): the phases partition the fluid, with
  its multi-label contouring, volume smoothing and morphology beside it.

Each module provides ``kernels(positions, phase, p)`` (the kernel data of
:mod:`mpfluids.surface.splat` for the resolved parameters ``p``); ``fields(grid, phase,
kernels, volumes, n_phases, p, stats)`` (one implicit function per phase, positive inside)
is :func:`.mueller2003.fields` for both per-phase methods (Yu & Turk's field, Eq. 25, is
Eq. 22 with their kernels) and :func:`.wang2019.fields` for the binary tree;
:data:`mpfluids.surface.METHODS` registers them.
"""
