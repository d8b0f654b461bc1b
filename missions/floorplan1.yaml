# The paper's floor plan 1 (Kulkarni et al. 2020, Table I): 50 m x 100 m, 7 inner walls,
# 1 door, 2 windows, victim at (45, 90). The paper gives no drawing; this layout is ours:
# a south lobby, a central corridor running north, a west wing, an east room and, in the
# north-east corner, the victim's room, entered only through one door from the corridor.
# Its south wall has an interior glass window, so the RSS is high in the east room below it
# but the drone cannot pass: the straight line from the start is blocked.
name: floorplan1
floorplan:
  size_m: [50, 100]
  wall_height_m: 3.0
  outer_walls: {thickness_m: 0.3, material: concrete}
  walls:
    - {from: [30, 75], to: [50, 75], thickness_m: 0.2, material: concrete}   # victim room, south
    - {from: [30, 75], to: [30, 100], thickness_m: 0.2, material: concrete}  # victim room, west
    - {from: [0, 40], to: [20, 40], thickness_m: 0.2, material: brick}       # lobby north, west part
    - {from: [30, 40], to: [50, 40], thickness_m: 0.2, material: brick}      # lobby north, east part
    - {from: [20, 40], to: [20, 85], thickness_m: 0.2, material: brick}      # corridor, west side
    - {from: [30, 40], to: [30, 65], thickness_m: 0.2, material: brick}      # corridor, east side
    - {from: [0, 70], to: [12, 70], thickness_m: 0.1, material: plasterboard}  # west wing partition
  openings:
    - {kind: door, center: [30, 85], width_m: 1.2}
    - {kind: window, center: [40, 75], width_m: 3.0, material: glass}
    - {kind: window, center: [50, 20], width_m: 2.0, material: glass}
victim:
  position: [45, 90]
  height_m: 1.0
  tx_power_dbm: 25
  frequency_hz: 2.4e9
  antenna: {pattern: directional, boresight_deg: 225}
uav:
  start: [25, 5]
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
  eval_starts: [[5, 5]]        # Tables IV and V start from (5, 5)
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
