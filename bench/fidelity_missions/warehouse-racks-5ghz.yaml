# Fidelity benchmark plan (bench/bench_fidelity.py). Written by hand: `rf-world generate` was
# not on main when the benchmark was built. The issue's hard case: a racked warehouse at 5 GHz,
# six 1 m deep wooden racks (floor to roof) in a serpentine, so the aisles form one long
# zig-zag corridor and every rack between the drone and the victim costs some 30 dB.
name: warehouse-racks-5ghz
floorplan:
  size_m: [60, 42]
  wall_height_m: 6.0
  outer_walls: {thickness_m: 0.3, material: concrete}
  walls:
    - {from: [0, 6], to: [52, 6], thickness_m: 1.0, material: wood}
    - {from: [8, 12], to: [60, 12], thickness_m: 1.0, material: wood}
    - {from: [0, 18], to: [52, 18], thickness_m: 1.0, material: wood}
    - {from: [8, 24], to: [60, 24], thickness_m: 1.0, material: wood}
    - {from: [0, 30], to: [52, 30], thickness_m: 1.0, material: wood}
    - {from: [8, 36], to: [60, 36], thickness_m: 1.0, material: wood}
victim:
  position: [30, 21]
  height_m: 1.0
  tx_power_dbm: 25
  frequency_hz: 5.0e9
  antenna: {pattern: omni}
uav:
  start: [4, 3]
  altitude_m: 1.5
  receiver: {antenna: {pattern: directional}}
grid: {spacing_m: 1.0}
radio:
  reflections: 6              # the serpentine aisles need order 6 (bench_fidelity.py)
