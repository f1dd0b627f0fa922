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
# - viscosity 0.01 -> 0.2 m^2/s (both phases; 0.5 since issue 24, below): raised layout 24 % -> 6.5 % spray (the
#   light blue was thrown up to the lid: 0.05 m^2/s 12 %). At h = 0.2 m and c = 40 m/s
#   this is Monaghan's alpha = 10 nu / (h c) = 0.25, a usual WCSPH artificial viscosity.
# - speed_of_sound 60 -> 40 m/s: 1.5x fewer steps once the fluid is slow (CFL on c + |v|);
#   the collapse reaches 2 sqrt(g 5 m) = 14 m/s; max rho/rho0 - 1 0.2 (one particle; 0.16
#   at 60 m/s), spray 4.8 % (3.6 % at 60 m/s) with both columns 5 m tall.
# - interfacial_tension 0.5 kept: 0 gives the same spray (24 % and 24 %, raised layout).
#
# Issue 24 (end at rest in layers): no-slip walls and nu = 0.5 m^2/s from t = 0 (were free-slip
# and 0.2). The collapse leaves a standing wave along the 12 m box (period about 2 L / sqrt(g H)
# = 4 s at the 3.4 m depth) that free-slip walls and nu = 0.2 hardly damp (viscous decay of
# that mode about 4 nu k^2 = 0.05 /s): the WCSPH run to 4.5 s kept 17.5 % of its largest kinetic
# energy (default profile), and DFSPH to 7.9 s (issue 25) still 4.5 %, the wave running up the
# end walls. No-slip walls add a bottom boundary layer (sqrt(2 nu / omega) = 0.8 m deep) that
# takes the wave's energy; nu = 0.5 is Monaghan's alpha = 10 nu / (h c) = 0.63 at h = 0.2 m and
# c = 40 m/s. Measured from t = 0 at scale 0.1 (25k particles): kinetic energy 4.4 % of its
# largest at 4.5 s, 0.6 % at 5.5 s, 0.2-0.4 % from 6 s on; wrong-order 0.020 at 4.5 s, 0.016 at
# 6 s; nothing above the surface from 4.5 s on. (nu = 1.0 with no-slip: 0.9 % only at 6.5 s and
# wrong-order 0.033, the heavier damping slowing the separation too.) Both profiles end at 9 s,
# a margin for the finer lattices, whose numerical damping is smaller; their health tables show
# the figures at their own scale.
name: dam_break_2phase
particle_diameter: 0.1
support_radius: 0.2
seed: 1
container: {shape: box, min: [0, 0, 0], max: [12, 6, 10], closed: true}
phases:
  - {name: blue, rest_density: 200, viscosity: 0.5, color: [0.2, 0.4, 1.0]}
  - {name: yellow, rest_density: 1000, viscosity: 0.5, color: [1.0, 0.8, 0.1]}
fluid:
  - {phase: blue, shape: box, min: [0, 0, 0], max: [6, 6, 3.5]}        # 60 x 60 x 35
  - {phase: yellow, shape: box, min: [7.8, 0, 0], max: [12, 6, 5]}     # 42 x 60 x 50
emitters: []
physics: {wall_friction: no_slip, gravity: [0, 0, -9.81], speed_of_sound: 40, interfacial_tension: 0.5, cfl: 0.4}
time: {end: 9.0, frame_interval: 0.1}
