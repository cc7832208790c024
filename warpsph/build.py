"""Every kernel module warpsph can build, for ahead-of-time compilation checks (no GPU needed)."""
import itertools

import warp as wp

from warpsph.kernels.common import KERNEL_NAMES


def all_modules(dims=(1, 2, 3), dtypes=(wp.float32, wp.float64), kernels=KERNEL_NAMES, orders=(0, 1, 2),
                fast_math=False, packed=True):
    """{name: module}; `packed` adds the force pass on packed neighbour records and their pack kernel."""
    from warpsph.kernels.adapt import adapt_kernels
    from warpsph.kernels.density import density_kernels
    from warpsph.kernels.open import open_kernels
    from warpsph.kernels.shift import shift_kernels
    from warpsph.kernels.walls import wall_kernels
    from warpsph.kernels.forces import force_kernels
    from warpsph.kernels.forces_half import half_force_kernels
    from warpsph.kernels.gradients import gradient_kernels
    from warpsph.kernels.grid import grid_kernels
    from warpsph.kernels.grid_fine import grid_fine_kernels
    from warpsph.kernels.grid_half import grid_half_kernels
    from warpsph.kernels.grid_reuse import reuse_kernels
    from warpsph.kernels.integrate import integrate_kernels
    from warpsph.kernels.records import record_kernels

    mods = {}

    def add(ns):
        for k in vars(ns).values():
            if isinstance(k, wp.Kernel):
                mods[k.module.name] = k.module

    for dim, dt in itertools.product(dims, dtypes):
        add(grid_kernels(dim, dt))
        add(grid_half_kernels(dim, dt))
        add(grid_fine_kernels(dim, dt))
        add(reuse_kernels(dim, dt))
        add(integrate_kernels(dim, dt))
        add(open_kernels(dim, dt))
        for kern in kernels:
            add(density_kernels(dim, dt, kern))
            add(wall_kernels(dim, dt, kern))
            add(adapt_kernels(dim, dt, kern))
            add(shift_kernels(dim, dt, kern))
            for order in orders:
                add(gradient_kernels(dim, dt, kern, order))
                add(force_kernels(dim, dt, kern, order))
                add(half_force_kernels(dim, dt, kern, order))
                if packed:
                    add(gradient_kernels(dim, dt, kern, order, False, True))
                    add(force_kernels(dim, dt, kern, order, False, True))
            if dt == wp.float32 and fast_math:
                add(density_kernels(dim, dt, kern, True))
                add(gradient_kernels(dim, dt, kern, 2, True))
                add(force_kernels(dim, dt, kern, 2, True))
                if packed:
                    add(gradient_kernels(dim, dt, kern, 2, True, True))
                    add(force_kernels(dim, dt, kern, 2, True, True))
    # the driver's status block, and the reorder's gather, put-back and copy of every field type
    from warpsph.kernels.grid import permute_kernel
    from warpsph.kernels.integrate import status_kernel
    from warpsph.particles import FIELDS, field_type
    k = status_kernel()
    mods[k.module.name] = k.module
    for dim, dt in itertools.product(dims, dtypes):
        for order in orders if packed else ():
            add(record_kernels(dim, dt, order))
        for kind in set(FIELDS.values()):
            k = permute_kernel(field_type(kind, dim, dt))  # defines its module's three kernels
            mods[k.module.name] = k.module
    return mods
