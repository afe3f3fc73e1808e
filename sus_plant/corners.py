"""The eight corners of the 8x8 vehicle, in the order of every per-corner array here."""

#: Corner names in state order: axle 1 (front) to 4 (rear), left before right.
CORNERS = tuple(f'axle{axle}_{side}' for axle in range(1, 5) for side in ('left', 'right'))
N_CORNERS = len(CORNERS)
