# Two-phase dam break (paper Figure 7, Table 1): 126,000 blue (200 kg/m^3) and 126,000
# yellow (1000 kg/m^3) particles, d = 0.1 m, h = 0.2 m, cubic spline.
# The heavy yellow column starts raised at the far end, the light blue one on the floor:
# they collide, mix, and must separate with yellow below.
# Container: the paper gives a 24 m domain; 252 m^3 of fluid on a 24 m x 24 m floor would
# be a 0.44 m sheet (4 particles), so we use a 12 m x 6 m x 10 m box inside that domain.
name: dam_break_2phase
particle_diameter: 0.1
support_radius: 0.2
seed: 1
container: {shape: box, min: [0, 0, 0], max: [12, 6, 10], closed: true}
phases:
  - {name: blue, rest_density: 200, viscosity: 0.01, color: [0.2, 0.4, 1.0]}
  - {name: yellow, rest_density: 1000, viscosity: 0.01, color: [1.0, 0.8, 0.1]}
fluid:
  - {phase: blue, shape: box, min: [0, 0, 0], max: [4.2, 6, 5]}        # 42 x 60 x 50
  - {phase: yellow, shape: box, min: [7.8, 0, 2], max: [12, 6, 7]}     # 42 x 60 x 50, raised 2 m
emitters: []
physics: {gravity: [0, 0, -9.81], speed_of_sound: 60, interfacial_tension: 0.5, cfl: 0.4}
time: {end: 10.0, frame_interval: 0.1}
