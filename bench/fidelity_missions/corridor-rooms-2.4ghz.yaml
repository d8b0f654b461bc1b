# Fidelity benchmark plan (bench/bench_fidelity.py). Written by hand: `rf-world generate` was
# not on main when the benchmark was built. An office corridor with ten rooms (plasterboard
# partitions, brick corridor walls, one door per room), windows on the north facade; the
# victim in the far north-east room, the drone at the corridor's west end.
name: corridor-rooms-2.4ghz
floorplan:
  size_m: [60, 24]
  wall_height_m: 3.0
  outer_walls: {thickness_m: 0.3, material: concrete}
  walls:
    - {from: [0, 10], to: [60, 10], thickness_m: 0.2, material: brick}
    - {from: [0, 14], to: [60, 14], thickness_m: 0.2, material: brick}
    - {from: [12, 0], to: [12, 10], thickness_m: 0.1, material: plasterboard}
    - {from: [24, 0], to: [24, 10], thickness_m: 0.1, material: plasterboard}
    - {from: [36, 0], to: [36, 10], thickness_m: 0.1, material: plasterboard}
    - {from: [48, 0], to: [48, 10], thickness_m: 0.1, material: plasterboard}
    - {from: [12, 14], to: [12, 24], thickness_m: 0.1, material: plasterboard}
    - {from: [24, 14], to: [24, 24], thickness_m: 0.1, material: plasterboard}
    - {from: [36, 14], to: [36, 24], thickness_m: 0.1, material: plasterboard}
    - {from: [48, 14], to: [48, 24], thickness_m: 0.1, material: plasterboard}
  openings:
    - {kind: door, center: [6, 10], width_m: 1.0}
    - {kind: door, center: [18, 10], width_m: 1.0}
    - {kind: door, center: [30, 10], width_m: 1.0}
    - {kind: door, center: [42, 10], width_m: 1.0}
    - {kind: door, center: [54, 10], width_m: 1.0}
    - {kind: door, center: [6, 14], width_m: 1.0}
    - {kind: door, center: [18, 14], width_m: 1.0}
    - {kind: door, center: [30, 14], width_m: 1.0}
    - {kind: door, center: [42, 14], width_m: 1.0}
    - {kind: door, center: [52, 14], width_m: 1.0}
    - {kind: window, center: [30, 24], width_m: 3.0, material: glass}
    - {kind: window, center: [54, 24], width_m: 3.0, material: glass}
victim:
  position: [56, 20]
  height_m: 1.0
  tx_power_dbm: 25
  frequency_hz: 2.4e9
  antenna: {pattern: omni}
uav:
  start: [2, 12]
  altitude_m: 1.5
  receiver: {antenna: {pattern: directional}}
grid: {spacing_m: 1.0}
radio:
  reflections: 2
