# Fidelity benchmark plan (bench/bench_fidelity.py). Written by hand: `rf-world generate` was
# not on main when the benchmark was built. A hospital wing at 5 GHz: a concrete corridor with
# patient rooms on both sides (brick partitions, one 1.2 m door each); the victim in the
# far north-east room.
name: hospital-wing-5ghz
floorplan:
  size_m: [70, 22]
  wall_height_m: 3.0
  outer_walls: {thickness_m: 0.3, material: concrete}
  walls:
    - {from: [0, 8], to: [70, 8], thickness_m: 0.2, material: concrete}
    - {from: [0, 14], to: [70, 14], thickness_m: 0.2, material: concrete}
    - {from: [14, 0], to: [14, 8], thickness_m: 0.2, material: brick}
    - {from: [28, 0], to: [28, 8], thickness_m: 0.2, material: brick}
    - {from: [42, 0], to: [42, 8], thickness_m: 0.2, material: brick}
    - {from: [56, 0], to: [56, 8], thickness_m: 0.2, material: brick}
    - {from: [14, 14], to: [14, 22], thickness_m: 0.2, material: brick}
    - {from: [28, 14], to: [28, 22], thickness_m: 0.2, material: brick}
    - {from: [42, 14], to: [42, 22], thickness_m: 0.2, material: brick}
    - {from: [56, 14], to: [56, 22], thickness_m: 0.2, material: brick}
  openings:
    - {kind: door, center: [7, 8], width_m: 1.2}
    - {kind: door, center: [21, 8], width_m: 1.2}
    - {kind: door, center: [35, 8], width_m: 1.2}
    - {kind: door, center: [49, 8], width_m: 1.2}
    - {kind: door, center: [63, 8], width_m: 1.2}
    - {kind: door, center: [7, 14], width_m: 1.2}
    - {kind: door, center: [21, 14], width_m: 1.2}
    - {kind: door, center: [35, 14], width_m: 1.2}
    - {kind: door, center: [49, 14], width_m: 1.2}
    - {kind: door, center: [60, 14], width_m: 1.2}
victim:
  position: [65, 19]
  height_m: 1.0
  tx_power_dbm: 25
  frequency_hz: 5.0e9
  antenna: {pattern: omni}
uav:
  start: [2, 11]
  altitude_m: 1.5
  receiver: {antenna: {pattern: directional}}
grid: {spacing_m: 1.0}
radio:
  reflections: 4              # order 4 pays here (bench/bench_fidelity.py)
