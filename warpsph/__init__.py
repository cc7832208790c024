"""warpsph: adaptive-resolution compressible SPH (MAGMA2 MI1) on NVIDIA Warp."""
__version__ = "0.1.0"
