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
