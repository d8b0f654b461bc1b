# Fidelity benchmark plan (bench/bench_fidelity.py). Written by hand: `rf-world generate` was
# not on main when the benchmark was built. An open-plan office at 2.4 GHz: a glass-walled
# meeting room in the middle, a plasterboard service core in the south-east; the victim in
# the north-east corner behind the meeting room, the drone in the south-west corner.
name: office-glass-2.4ghz
floorplan:
  size_m: [40, 30]
  wall_height_m: 3.0
  outer_walls: {thickness_m: 0.3, material: concrete}
  walls:
    - {from: [15, 10], to: [25, 10], thickness_m: 0.012, material: glass}
    - {from: [25, 10], to: [25, 20], thickness_m: 0.012, material: glass}
    - {from: [25, 20], to: [15, 20], thickness_m: 0.012, material: glass}
    - {from: [15, 20], to: [15, 10], thickness_m: 0.012, material: glass}
    - {from: [30, 0], to: [30, 12], thickness_m: 0.1, material: plasterboard}
    - {from: [30, 12], to: [40, 12], thickness_m: 0.1, material: plasterboard}
    - {from: [0, 22], to: [10, 22], thickness_m: 0.1, material: plasterboard}
  openings:
    - {kind: door, center: [20, 10], width_m: 1.0}
    - {kind: door, center: [30, 6], width_m: 1.0}
    - {kind: window, center: [20, 30], width_m: 6.0, material: glass}
victim:
  position: [36, 26]
  height_m: 1.0
  tx_power_dbm: 25
  frequency_hz: 2.4e9
  antenna: {pattern: omni}
uav:
  start: [3, 3]
  altitude_m: 1.5
  receiver: {antenna: {pattern: directional}}
grid: {spacing_m: 1.0}
radio:
  reflections: 4              # order 4 pays here (bench/bench_fidelity.py)
