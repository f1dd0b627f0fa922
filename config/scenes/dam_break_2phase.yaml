# Two-phase dam break (paper Figure 7, Table 1): 126,000 blue (200 kg/m^3) and 126,000
# yellow (1000 kg/m^3) particles, d = 0.1 m, h = 0.2 m, cubic spline.
# Two columns at the two ends of the box: the light blue and the taller heavy yellow
# collapse, meet, mix, and must separate with yellow below.
# Container: the paper gives a 24 m domain; 252 m^3 of fluid on a 24 m x 24 m floor would
# be a 0.44 m sheet (4 particles), so we use a 12 m x 6 m x 10 m box inside that domain.
#
# Changes against the first version of this scene (issue 12: spray; paper counts and
# densities kept), measured with the spray fraction (particles with fewer than 10
# neighbours within h), largest after the first impact, first 2.5 s, scale 0.05:
# - Layout: the yellow column (42 x 60 x 50) stands on the floor at the far end (it was
#   raised 2 m, z = 2 .. 7, and fell 7 m onto the blue); the blue column is 6 m x 6 m x
#   3.5 m (60 x 60 x 35; was 4.2 x 6 x 5 m, 42 x 60 x 50), so the gap is 1.8 m (was 3.6 m)
#   and the heavy column is the taller one. Spray at viscosity 0.2, c = 40: raised 2 m
#   6.5 % (c = 60), raised 0.5 m 5.6 %, both on the floor at 5 m 4.8 %, this layout 1.7 %
#   (1.3 % at scale 0.25). The phases lie in layers (wrong-order fraction < 0.1) from
#   t = 4 s on (scale 0.05), 0.005 at 6 s.
# - viscosity 0.01 -> 0.2 m^2/s (both phases): raised layout 24 % -> 6.5 % spray (the
#   light blue was thrown up to the lid: 0.05 m^2/s 12 %). At h = 0.2 m and c = 40 m/s
#   this is Monaghan's alpha = 10 nu / (h c) = 0.25, a usual WCSPH artificial viscosity.
# - speed_of_sound 60 -> 40 m/s: 1.5x fewer steps once the fluid is slow (CFL on c + |v|);
#   the collapse reaches 2 sqrt(g 5 m) = 14 m/s; max rho/rho0 - 1 0.2 (one particle; 0.16
#   at 60 m/s), spray 4.8 % (3.6 % at 60 m/s) with both columns 5 m tall.
# - interfacial_tension 0.5 kept: 0 gives the same spray (24 % and 24 %, raised layout).
#
# Issue 24 (end at rest in layers; default profile, scale 0.26) is NOT met by this scene yet:
# the collapse leaves a standing wave along the 12 m box (period about 2 L / sqrt(g H) = 4 s
# at the 3.4 m depth) that free-slip walls and nu = 0.2 m^2/s hardly damp (viscous decay of
# that mode about 4 nu k^2 = 0.05 /s). WCSPH (the committed default run): kinetic energy 17.5 %
# of its largest at 4.5 s, wrong-order 0.062. pressure_solver: dfsph from t = 0 (issue 25; the
# same scene otherwise), to 7.9 s: 1,997 steps to 4.5 s (WCSPH 3,647), largest density error
# of any step 1.8 % to 4.5 s, 2.0 % to 7.9 s (WCSPH 17.8 % in the frames); wrong-order 0.056
# at 4.5 s, 0.036 at 5 s, 0.007-0.018 from 6 s on; interface 1.18x (4.5 s), 1.12x (6 s), 1.05x
# (7.9 s) a flat one across the box (72 m^2): layered, but sloshing: kinetic energy 17.6 % (4.5 s), 6.7 % (5 s),
# 22.7 % (6 s), 8.5 % (7.2 s), 4.5 % (7.9 s) of its largest, the wave running up the end walls
# (speeds to 22 m/s at 6.5 s). 3,797 steps to 7.9 s, 1,228 CPU seconds at load 6-8.
# Damping the wave (tried as a continuation of the committed WCSPH run from its 4.5 s frame,
# WCSPH, so the first 4.5 s are those of nu = 0.2): no-slip walls (physics.wall_friction:
# no_slip; a bottom boundary layer sqrt(2 nu / omega) = 0.8 m deep) and nu = 0.5 m^2/s
# (alpha = 10 nu / (h c) = 0.4 at scale 0.26): the next kinetic-energy peak 136 kJ at 6.1 s
# (12.6 %; 22.7 % free-slip at nu = 0.2, dfsph), 53 kJ (4.9 %) at 7 s; wrong-order 0.012-0.018,
# interface 1.27x flat at 7 s; 1,839 steps from 4.5 s to 7 s, 222 s wall on the idle machine.
# Halving the peaks every half period (2 s), 1 % comes near 14 s: some 11,000 WCSPH steps,
# about 16 min of this job alone at the committed run's 0.087 s a step: beyond this profile's
# 30 min with the other jobs. So the dam break keeps 4.5 s and the scene its free-slip walls
# and nu = 0.2 until a run to rest fits (a faster solver, or a stronger damping to agree on).
name: dam_break_2phase
particle_diameter: 0.1
support_radius: 0.2
seed: 1
container: {shape: box, min: [0, 0, 0], max: [12, 6, 10], closed: true}
phases:
  - {name: blue, rest_density: 200, viscosity: 0.2, color: [0.2, 0.4, 1.0]}
  - {name: yellow, rest_density: 1000, viscosity: 0.2, color: [1.0, 0.8, 0.1]}
fluid:
  - {phase: blue, shape: box, min: [0, 0, 0], max: [6, 6, 3.5]}        # 60 x 60 x 35
  - {phase: yellow, shape: box, min: [7.8, 0, 0], max: [12, 6, 5]}     # 42 x 60 x 50
emitters: []
physics: {gravity: [0, 0, -9.81], speed_of_sound: 40, interfacial_tension: 0.5, cfl: 0.4}
time: {end: 6.0, frame_interval: 0.1}
