# Fidelity benchmark plan (bench/bench_fidelity.py). Written by hand: `rf-world generate` was
# not on main when the benchmark was built. An L-shaped brick corridor at 5 GHz round a block
# of four rooms: the victim at the end of the west leg, the drone at the end of the south leg,
# so the signal has to turn the corner (or cross the rooms).
name: l-corridor-brick-5ghz
floorplan:
  size_m: [40, 40]
  wall_height_m: 3.0
  outer_walls: {thickness_m: 0.3, material: concrete}
  walls:
    - {from: [6, 6], to: [40, 6], thickness_m: 0.2, material: brick}
    - {from: [6, 6], to: [6, 40], thickness_m: 0.2, material: brick}
    - {from: [23, 6], to: [23, 40], thickness_m: 0.2, material: brick}
    - {from: [6, 23], to: [40, 23], thickness_m: 0.2, material: brick}
  openings:
    - {kind: door, center: [14, 6], width_m: 1.0}
    - {kind: door, center: [32, 6], width_m: 1.0}
    - {kind: door, center: [6, 14], width_m: 1.0}
    - {kind: door, center: [6, 32], width_m: 1.0}
victim:
  position: [3, 37]
  height_m: 1.0
  tx_power_dbm: 25
  frequency_hz: 5.0e9
  antenna: {pattern: omni}
uav:
  start: [37, 3]
  altitude_m: 1.5
  receiver: {antenna: {pattern: directional}}
grid: {spacing_m: 1.0}
radio:
  reflections: 4              # order 4 pays here (bench/bench_fidelity.py)
