"""Bodies and their ghost particles, in one import: the shapes and `Walls` (warpsph.geometry), lattices and
fluid fields (warpsph.lattices), ghost layers (warpsph.ghosts). Scenes may import from here or from the three
modules."""
from warpsph.geometry import Interval, Polygon, TriMesh, Walls, biconvex, circle, ramp, rectangle, sphere
from warpsph.ghosts import fitted_ghosts, ghost_depth, ghost_fields, particles_with_walls
from warpsph.lattices import (banded_lattice, fluid_fields, inlet_layer, join_particles, lattice,
                              refined_band_top)

__all__ = ["Interval", "Polygon", "TriMesh", "Walls", "banded_lattice", "biconvex", "circle", "fitted_ghosts",
           "fluid_fields", "ghost_depth", "ghost_fields", "inlet_layer", "join_particles", "lattice",
           "particles_with_walls", "ramp", "rectangle", "refined_band_top", "sphere"]
