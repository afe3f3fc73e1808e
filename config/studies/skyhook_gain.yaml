# The continuous skyhook's gain against passive damping on ISO 8608 class C and D roads at
# two speeds, each on 4 vehicles of random payload (the same 4 for every case).
# Keys and their meaning: docs/studies.md. SI units.
kind: grid
laws: [passive, continuous_skyhook]
roads: [iso8608]
duration_s: 10.0
start_s: 2.0                     # metrics from here: the Wk filter has settled
axes:
  continuous_skyhook.skyhook_gain_N_s_per_m: [10000.0, 20000.0, 44000.0]
  iso8608.road_class: [C, D]
  iso8608.speed_m_per_s: {linspace: [10.0, 20.0, 2]}
  vehicle.sprung_mass_kg: {normal: [22000.0, 1500.0]}
draws: 4
seed: 1
