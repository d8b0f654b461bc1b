# The paper's floor plan 2 (Kulkarni et al. 2020, Table I): 63 m x 43 m, 10 inner walls,
# 1 door, no windows, victim at (38, 27). The layout is ours: an office floor whose centre
# room holds the victim and opens only to the north, so from the start office in the south-west
# corner the drone must go out, round the room and in through its door.
name: floorplan2
floorplan:
  size_m: [63, 43]
  wall_height_m: 3.0
  outer_walls: {thickness_m: 0.3, material: concrete}
  walls:
    - {from: [30, 20], to: [46, 20], thickness_m: 0.2, material: concrete}   # victim room, south
    - {from: [30, 20], to: [30, 34], thickness_m: 0.2, material: concrete}   # victim room, west
    - {from: [46, 20], to: [46, 34], thickness_m: 0.2, material: concrete}   # victim room, east
    - {from: [30, 34], to: [46, 34], thickness_m: 0.2, material: concrete}   # victim room, north
    - {from: [0, 15], to: [16, 15], thickness_m: 0.2, material: brick}       # start office, north
    - {from: [16, 0], to: [16, 10], thickness_m: 0.2, material: brick}       # start office, east
    - {from: [52, 0], to: [52, 14], thickness_m: 0.1, material: plasterboard}  # south-east office
    - {from: [52, 28], to: [63, 28], thickness_m: 0.1, material: plasterboard} # north-east office
    - {from: [12, 26], to: [12, 43], thickness_m: 0.1, material: plasterboard} # north-west office
    - {from: [20, 20], to: [20, 36], thickness_m: 0.2, material: brick}      # west corridor wall
  openings:
    - {kind: door, center: [41, 34], width_m: 1.2}
victim:
  position: [38, 27]
  height_m: 1.0
  tx_power_dbm: 25
  frequency_hz: 2.4e9
  antenna: {pattern: directional, boresight_deg: 0}
uav:
  start: [5, 5]
  altitude_m: 1.5
  speed_mps: 1.0
  radius_m: 0.3
  receiver: {antenna: {pattern: directional}}
grid: {spacing_m: 1.0}
search:
  found_radius_m: 2.0
  # The paper's rule, P_tx - FSPL(found radius) (-21.07 dBm here), not the default `ring`:
  # keeps the paper reproduction (`companion reproduce`) bit-for-bit unchanged.
  found_rule: paper
  max_steps: 500
radio:
  reflections: 2
  shadowing: {sigma_db: 0.0, corr_m: 6.0}
  fading: none
  noise_db: 0.0
  seed: 0
training:
  # alpha and gamma below are the paper's and apply to `algorithm: paper`; the default
  # algorithm uses its own preset (alpha 1, gamma 1; see companion/training/config.py) unless
  # `companion train --alpha/--gamma` say otherwise. `companion train` prints what it uses.
  episodes: 30000
  starts: mission
  alpha: 0.1
  gamma: 0.95
  epsilon: {start: 1.0, end: 0.05, decay_episodes: 20000}
  seed: 0
