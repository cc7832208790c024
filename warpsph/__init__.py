"""warpsph: adaptive-resolution compressible SPH (MAGMA2 MI1) on NVIDIA Warp."""
__version__ = "0.1.0"


def quiet_warp():
    """Keep Warp's start-up banner and per-module load lines out of the output (warnings stay)."""
    import warp as wp
    wp.config.log_level = wp.LOG_WARNING


# what Warp's native library prints when a machine has no CUDA driver: noise on a CPU run
_NO_DRIVER = "Could not find or load the NVIDIA CUDA driver"


def init_warp():
    """wp.init() with Warp's banner off and its native "no CUDA driver" warning held back (a CPU run needs no
    driver); any other line Warp prints while starting is passed on."""
    import os
    import sys
    import tempfile

    import warp as wp
    quiet_warp()
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            wp.init()
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        tmp.seek(0)
        text = tmp.read().decode(errors="replace")
    for line in text.splitlines():
        if _NO_DRIVER not in line:
            print(line, file=sys.stderr)
