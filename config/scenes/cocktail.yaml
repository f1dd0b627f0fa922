# Cocktail (paper Figure 9): 30,005 yellow particles (300 kg/m^3) poured into a goblet,
# then 109,802 red ones (1000 kg/m^3); the heavier red must sink below the yellow.
# The goblet's inner wall is the profile [radius, height] revolved about the z axis;
# it holds about 232 m^3 and the two fluids fill it to about z = 5 m.
#
# Changes against the first version of this scene (issue 12: no particle may leave the
# goblet; paper counts and densities kept). That version poured from z = 8 m (1 m above
# the rim) at 5 m/s through discs of 1 m and lost 288 of 5,300 particles at scale 0.05:
# the jet hit the bottom at 12.7 m/s and threw the light yellow over the rim.
# - The pour starts inside the goblet, 1 m below its rim and 1 m above the final level:
#   discs at z = 6.0 m (were 8.0 m) of radius 1.6 m (was 1.0 m) at 2.5 m/s (was 5 m/s),
#   so the jet falls 5 m at most and hits at 10 m/s. The flow, about 19 m^3/s at scale 1,
#   is 1.2x the old one: yellow pours for 1.6 s, red from t = 2.0 s (was 2.5 s) for 5.8 s.
#   From z = 7.3 m, just above the rim, 3 particles still left over the rim at t = 10.5 s
#   (scale 0.05), when the light yellow layer sloshed on the settling red.
# - viscosity 0.01 -> 0.2 m^2/s (both phases): with 0.01 the first particles to hit the
#   bottom were squeezed out at twice their impact speed (up to 35 m high) and 134 left.
# - speed_of_sound 60 -> 40 m/s: 1.5x fewer steps once the pool is calm; max rho/rho0 - 1 0.25.
# Measured at scale 0.05 to t = 12 s: 0 lost; the pour ends at 8.1 s, the wrong-order
# fraction stays < 0.1 from 8.7 s on (0.014 at 12 s); spray after the pour < 0.3 % (the
# falling jet itself counts as spray: stretched by its fall, its layers lie farther apart
# than h). At scale 0.25 to t = 9 s: 0 lost, wrong-order 0.10 at 9 s.
#
# Issue 24 (the drink ends calm, at rest in layers), default profile (scale 0.26):
# - The red pour ends on a ramp, taper 18000 (emitters[].taper; README "Scene files"): its last
#   18,000 particles (4,680 at scale 0.26) leave through a disc narrowing about its centre, the
#   flow falling linearly to nothing over 2 x 18,000 / 18,900 per s = 1.9 s, so the pour ends at
#   9.0 s instead of 8.1 s (full flow to 7.1 s). With the abrupt end the crater the red jet dug
#   through the yellow closed at once and threw a column up: the committed default run had 422
#   particles more than 2 d above the fill level at 10 s, up to 28 d (4.4 m), speeds to 11.9
#   m/s at 9 s, the interface 1.73x a flat one across the goblet (45.9 m^2 at z = 4.35 m) and
#   kinetic energy 4.7 % of its largest (361 kJ). With the taper (continued from that run's
#   t = 7.0 s frame, before the ramp begins, with this scene; WCSPH): no column (speeds at most
#   7.3 m/s from 7 s on), at most 110 particles above the surface + 2 d (3.6 d high: the slosh
#   at 10 s), none from 10.8 s on. Kinetic energy 7.0 kJ at 12 s (1.9 % of the largest), 3.8
#   kJ (1.05 %) at 13.2 s, 3.3 kJ (0.92 %) at 13.4 s, 3.0 kJ (0.83 %) at 14 s; wrong-order
#   0.033 at 12 s, 0.018 at 13.4 s, 0.013 at 14 s; the interface 1.32x flat at 12 s, 1.12x at
#   14 s; none above the surface from 10.8 s on. So config/config.yaml ends at 14 s (the first
#   frames under 1 % come at 13.4 s). 712 steps a simulated second once the pour is done
#   (3,562 from 7 s to 12 s, 1,314 from 12 s to 14 s: 36 s wall on the idle machine).
name: cocktail
particle_diameter: 0.1
support_radius: 0.2
seed: 3
container:
  shape: goblet
  center: [0, 0]
  profile: [[0, 1.0], [1.5, 1.1], [2.6, 1.6], [3.4, 2.6], [3.8, 4.0], [3.9, 5.5], [3.8, 7.0]]
phases:
  - {name: yellow, rest_density: 300, viscosity: 0.2, color: [1.0, 0.8, 0.1]}
  - {name: red, rest_density: 1000, viscosity: 0.2, color: [0.85, 0.1, 0.15]}
fluid: []
emitters:
  - {phase: yellow, center: [0, 0, 6.0], normal: [0, 0, -1], radius: 1.6, speed: 2.5, start: 0.0, max_particles: 30005}
  - {phase: red, center: [0.8, 0, 6.0], normal: [0, 0, -1], radius: 1.6, speed: 2.5, start: 2.0, max_particles: 109802,
     taper: 18000}
physics: {gravity: [0, 0, -9.81], speed_of_sound: 40, interfacial_tension: 0.5, cfl: 0.4}
time: {end: 12.0, frame_interval: 0.1}
