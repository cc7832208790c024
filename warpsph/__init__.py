"""warpsph: adaptive-resolution compressible SPH (MAGMA2 MI1) on NVIDIA Warp."""
__version__ = "0.1.0"


def quiet_warp():
    """Keep Warp's start-up banner and per-module load lines out of the output (warnings stay)."""
    import warp as wp
    wp.config.log_level = wp.LOG_WARNING
