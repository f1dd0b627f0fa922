# Cocktail (paper Figure 9): 30,005 yellow particles (300 kg/m^3) poured into a goblet,
# then 109,802 red ones (1000 kg/m^3); the heavier red must sink below the yellow.
# The goblet's inner wall is the profile [radius, height] revolved about the z axis;
# it holds about 232 m^3 and the two fluids fill it to about z = 5 m.
name: cocktail
particle_diameter: 0.1
support_radius: 0.2
seed: 3
container:
  shape: goblet
  center: [0, 0]
  profile: [[0, 1.0], [1.5, 1.1], [2.6, 1.6], [3.4, 2.6], [3.8, 4.0], [3.9, 5.5], [3.8, 7.0]]
phases:
  - {name: yellow, rest_density: 300, viscosity: 0.01, color: [1.0, 0.8, 0.1]}
  - {name: red, rest_density: 1000, viscosity: 0.01, color: [0.85, 0.1, 0.15]}
fluid: []
emitters:
  - {phase: yellow, center: [0, 0, 8.0], normal: [0, 0, -1], radius: 1.0, speed: 5.0, start: 0.0, max_particles: 30005}
  - {phase: red, center: [0.8, 0, 8.0], normal: [0, 0, -1], radius: 1.0, speed: 5.0, start: 2.5, max_particles: 109802}
physics: {gravity: [0, 0, -9.81], speed_of_sound: 60, interfacial_tension: 0.5, cfl: 0.4}
time: {end: 14.0, frame_interval: 0.1}
