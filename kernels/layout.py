"""Names the kernels and the library share: the particle tags and the slots of the device clock.

The kernels compare against the plain integers (Warp folds module constants into the generated code); Python
code may use the `Tag` enum, whose members are the same integers.
"""
from enum import IntEnum


class Tag(IntEnum):
    FLUID = 0   # integrated by the scheme
    GHOST = 1   # inside a body, mirrors the fluid next to the wall (kernels/walls.py)
    WALL = 2    # reserved
    BUFFER = 3  # moves with its constant velocity, state frozen (infinite-medium ends, outlets)
    INLET = 4   # like a buffer, but turns into fluid once it crosses the inlet plane
    DRIVEN = 5  # state prescribed by the scene every evaluation, moves with it (Scene.driven)


FLUID, GHOST, WALL, BUFFER, INLET, DRIVEN = (int(t) for t in Tag)

# the device clock (float64): time, this step's dt, the target time of the current advance, the last real
# step's dt, the dt floor and cap, and the dissipation switch's dt
T, DT, T_TARGET, DT_PREV, DT_FLOOR, DT_MAX, DT_SWITCH = range(7)
CLOCK_SLOTS = 7
