"""Column layout of the packed per-particle record ``P`` (float64, shape (N, 8)).

One particle's position, velocity, clock and diameter share one 64-byte cache line, so an
event that looks at a neighbour touches one line instead of four arrays in unrelated places.
Columns X..X+d-1 hold the position (at the particle's own clock T), V..V+d-1 the velocity; in
2D the z columns are unused.
"""

X = 0
V = 3
T = 6
D = 7
WIDTH = 8
