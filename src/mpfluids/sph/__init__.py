"""The simulation stage: weakly compressible multiphase SPH with the modified density model, or DFSPH on it.

``density`` (Eqs. 3, 7-10), ``forces`` (Eqs. 6, 17-21), ``boundary`` (Akinci et al. 2012),
``emitter`` (particle sources), ``dfsph`` (Bender & Koschier's divergence-free and
constant-density solves on the number density), ``simulate`` (the time loop and frame output).
"""
