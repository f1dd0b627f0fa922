# Three-phase dam break in a cylinder (paper Figure 8, Table 2): 3 x 13,325 particles,
# red 300, blue 900, yellow 100 kg/m^3, d = 0.1 m, h = 0.2 m.
# A column stacked in reverse density order (yellow, the lightest, at the bottom; blue,
# the heaviest, on top) stands against one side of the cylinder and is released: the
# fluids collapse, mix, and must settle in three layers, yellow on top.
#
# Changes against the first version of this scene (issue 12: spray; paper counts, densities
# and layout kept), measured with the spray fraction (particles with fewer than 10
# neighbours within h), largest after the first impact, at scale 0.1 (0.25 in brackets):
# - viscosity 0.01 -> 0.5 m^2/s (all phases): the collapsing column runs up the far,
#   curved wall and throws the lightest phase (yellow, 100 kg/m^3, 9x lighter than blue)
#   into the air: 0.2 m^2/s gives 9.0 % (8.0 %) spray, 0.5 m^2/s for yellow alone 7.3 %,
#   0.5 m^2/s for all phases 3.0 % (2.9 %). The phases lie in layers (wrong-order fraction
#   < 0.1) from t = 4.5 s on (4.0 s at 0.2 m^2/s). At h = 0.2 m and c = 50 m/s this is
#   Monaghan's alpha = 10 nu / (h c) = 0.5.
# - speed_of_sound 50 m/s (since the first version; issue 24 part 2 asks why): WCSPH's
#   stiffness, the compression going as (u_max / c)^2. The collapsing 3.9 m column runs up the
#   far wall, its fastest particle at 16.6 m/s (0.7 s, default profile), Mach 0.33: that run
#   compresses by at most 0.115 (rho/rho0 - 1 over the frames), 0.092 at the 99th percentile.
#   40 m/s, as the other two scenes, would take 1.2x fewer steps and compress about 1.5x more
#   (to some 0.18, the dam break's figure at its 14 m/s); 60 m/s 1.2x more steps for 0.7x.
#   With pressure_solver: dfsph c sets no pressure (only limits.max_speed = 3 c and the step of
#   a fluid at rest with no force), but dfsph is not used here (below).
#
# Issue 24 (the default profile, scale 0.3, ends where the phases are at rest in layers):
# measured by continuing the default profile's committed run (WCSPH, this scene) from its
# t = 5 s frame. At 5 s the kinetic energy is 0.32 % of its largest (202 kJ) and the
# interfaces 1.36x (blue-red) and 1.43x (red-yellow) the area of a flat one across the
# cylinder (28.3 m^2), but the wrong-order fraction is 0.079 (target 0.05): blobs of the
# lighter phases still rise along the wall. It falls about 0.01 a second: 0.070 at 5.9 s, 0.064
# at 6.2 s, 0.057 at 7 s, 0.051 at 7.8 s, 0.048 at 8 s, 0.044 at 8.5 s; the interfaces 1.26x /
# 1.25x at 7 s, 1.21x / 1.20x at 8 s, 1.18x / 1.18x at 8.5 s; kinetic energy 16-330 J (under
# 0.2 %), no particle above the surface. config/config.yaml ends at 8.5 s, leaving a margin
# under 0.05 (a run from t = 0 differs in its bits from this continuation). At scale 1 (the paper
# profile, WCSPH from t = 0) the fraction falls more slowly: 0.086 at 5 s, 0.068 at 7 s, 0.060 at
# 8 s, 0.056 at 8.5 s (kinetic energy under 0.1 % from 5.5 s on), so config/paper.yaml ends at
# 10 s. Cost (default profile): at rest the
# WCSPH step is c-limited, 850 steps a simulated second (1,955 from 6.2 s to 8.5 s, 112 s wall
# on the idle machine), so 8.5 s takes some 2,970 steps more than the 4,677 to 5 s.
# - pressure_solver stays wcsph, the paper's. dfsph (issue 25) at scale 0.3 went unstable at
#   t = 1.48 s (a yellow particle, 100 kg/m^3, pressed onto the floor under the 9x heavier blue
#   reached 1,049 m/s): its wall force was the WCSPH mirror's (factor 2), which made the solve's
#   diagonal negative for a particle pressed into a wall (mpfluids.sph.dfsph says why). With the
#   adjoint wall force (factor 1) dfsph runs this scene at scale 0.1 to 4 s: 1,180 steps, the
#   largest density error of any step 1.9 %, wrong-order 0.11 at 4 s; with the position
#   correction of over-compressed states (05a9b36) 1,206 steps (47 corrected), 0.99 %, 0.107.
name: cylinder_3phase
particle_diameter: 0.1
support_radius: 0.2
seed: 2
container: {shape: cylinder, center: [3, 3], radius: 3, bottom: 0, height: 8, closed: true}
phases:
  - {name: red, rest_density: 300, viscosity: 0.5, color: [0.9, 0.15, 0.1]}
  - {name: blue, rest_density: 900, viscosity: 0.5, color: [0.2, 0.4, 1.0]}
  - {name: yellow, rest_density: 100, viscosity: 0.5, color: [1.0, 0.8, 0.1]}
fluid:   # each block 25 x 41 x 13 = 13,325 sites
  - {phase: yellow, shape: box, min: [0.85, 0.95, 0.0], max: [3.35, 5.05, 1.3]}
  - {phase: red, shape: box, min: [0.85, 0.95, 1.3], max: [3.35, 5.05, 2.6]}
  - {phase: blue, shape: box, min: [0.85, 0.95, 2.6], max: [3.35, 5.05, 3.9]}
emitters: []
physics: {gravity: [0, 0, -9.81], speed_of_sound: 50, interfacial_tension: 0.5, cfl: 0.4}
time: {end: 7.0, frame_interval: 0.1}
