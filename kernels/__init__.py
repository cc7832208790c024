"""Warp kernels of warpsph, one module per stage; installed as `warpsph.kernels`."""
