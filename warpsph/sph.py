"""What scenes and analyses need of the SPH method, on the host: the kernels' support radius in units of h, the
kernel functions as numpy callables, and the particle tags. Scenes import these from here, never from the
Warp kernels."""
from warpsph.kernels.common import KERNEL_NAMES, SUPPORT, py_kernel
from warpsph.kernels.layout import Tag

__all__ = ["KERNEL_NAMES", "SUPPORT", "Tag", "kernel_function"]


def kernel_function(name, dim):
    """(W(r, h), dW/dr(r, h)) of the kernel `name` in `dim` dimensions, numpy functions (zero beyond SUPPORT h)."""
    return py_kernel(name, dim)
