"""The integer code of each kind of wall, defined once for everyone who needs it: the compiled
wall rules (:mod:`edmd.engine.walls`, :mod:`edmd.engine.gravity`), the engine state (which
derives from them whether a wall moves) and the wall models of :mod:`edmd.boundary`, which
lower themselves to these codes. Compiled code reads module-level integers as constants."""

KIND_PERIODIC = 0
KIND_WALL = 1
KIND_THERMAL = 2
KIND_SAWTOOTH = 3
KIND_SINUSOIDAL = 4

#: parameters per lowered wall: the columns of the engine's ``Walls.params``
N_WALL_PARAMS = 4
