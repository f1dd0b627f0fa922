"""The simulation stage: weakly compressible multiphase SPH with the modified density model.

``density`` (Eqs. 3, 7-10), ``forces`` (Eqs. 6, 17-21), ``boundary`` (Akinci et al. 2012),
``emitter`` (particle sources), ``simulate`` (the time loop and frame output).
"""
