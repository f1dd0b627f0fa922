"""The surface methods, one module per paper.

- :mod:`.mueller2003`: Mueller, Charypar & Gross 2003, the symmetric colour field (Eq. 22).
- :mod:`.yu_turk2013`: Yu & Turk 2013, anisotropic kernels per phase (Eqs. 24 to 32).
- :mod:`.wang2019`: Wang et al. 2019, all-phase anisotropic kernels (Eqs. 33 to 36) and the
  binary-tree signed colour field (section 6.2).
- :mod:`.partition`: this project's method (no paper): the phases partition the fluid, with
  its multi-label contouring, volume smoothing and morphology beside it.

Every method has one protocol: its module's ``extract(positions, phase, rest_density, p, *,
compute_meshes)`` takes the checked particles and the resolved parameters ``p`` (every
:class:`~mpfluids.surface.params.ExtractParams` value, defaults resolved) and returns a
:class:`~mpfluids.surface.result.SurfaceResult`; :data:`mpfluids.surface.METHODS` names
them and :data:`mpfluids.surface.extract.EXTRACTORS` holds their code. The three kernel methods share :func:`.kernel_fields.extract_with` and differ in two
steps: ``kernels(positions, phase, p)`` (the kernel data of :mod:`mpfluids.surface.splat`)
and ``fields(grid, phase, kernels, volumes, n_phases, p, stats)`` (one implicit function per
phase, positive inside), which is :func:`.mueller2003.fields` for both per-phase methods
(Yu & Turk's field, Eq. 25, is Eq. 22 with their kernels) and :func:`.wang2019.fields` for
the binary tree.
"""
