# The ride-limited speed of passive and continuous skyhook damping (NRMM): on ISO 8608
# roads the highest speed at which the absorbed power at the CG stays at or under 6 W, over
# half-sine bumps the highest at which the peak vertical CG acceleration stays at or under
# 2.5 g. Keys and their meaning: docs/studies.md. SI units.
kind: ride_limited_speed
laws: [passive, continuous_skyhook]
road_classes: [E, F, G, H]
bump_heights_m: [0.3, 0.4, 0.5]
speeds_m_per_s: [1.0, 30.0]      # searched between these
tolerance_m_per_s: 0.25
distance_m: 200.0                # of random road per run
