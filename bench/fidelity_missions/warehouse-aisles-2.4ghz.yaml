# Fidelity benchmark plan (bench/bench_fidelity.py). Written by hand: `rf-world generate` was
# not on main when the benchmark was built. A warehouse at 2.4 GHz: six 1 m deep wooden racks
# (floor to roof) in parallel, cross aisles at both ends; the victim deep in the fifth aisle.
name: warehouse-aisles-2.4ghz
floorplan:
  size_m: [50, 40]
  wall_height_m: 6.0
  outer_walls: {thickness_m: 0.3, material: concrete}
  walls:
    - {from: [8, 6], to: [42, 6], thickness_m: 1.0, material: wood}
    - {from: [8, 12], to: [42, 12], thickness_m: 1.0, material: wood}
    - {from: [8, 18], to: [42, 18], thickness_m: 1.0, material: wood}
    - {from: [8, 24], to: [42, 24], thickness_m: 1.0, material: wood}
    - {from: [8, 30], to: [42, 30], thickness_m: 1.0, material: wood}
    - {from: [8, 36], to: [42, 36], thickness_m: 1.0, material: wood}
victim:
  position: [25, 27]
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
