"""Every kernel module compiles for CUDA sm_90 with Warp's ahead-of-time compiler (no GPU needed)."""
import os

import pytest
import warp as wp

from warpsph.build import all_modules


def _modules():
    # the kernel and reconstruction variants share their code paths; cover every dim x dtype with
    # the cubic kernel at every order, and the other kernels at order 2
    mods = all_modules(kernels=("cubic",))
    mods.update(all_modules(orders=(2,)))
    mods.update(all_modules(dims=(2, 3), dtypes=(wp.float32,), kernels=("cubic",), orders=(), fast_math=True))
    return mods


@pytest.mark.parametrize("name", sorted(_modules()))
def test_module_builds_for_sm90(name, tmp_path):
    mod = _modules()[name]
    wp.compile_aot_module(mod, device=None, arch=90, module_dir=str(tmp_path))
    built = os.listdir(tmp_path)
    assert any(f.endswith(".cubin") or f.endswith(".ptx") for f in built), built


@pytest.mark.parametrize("dim", [2, 3])
def test_interpolation_builds_for_sm90(dim, tmp_path):
    """The renderer's interpolation kernel (warpsph render --device cuda)."""
    from warpsph.kernels.interp import interp_kernels
    k = interp_kernels(dim, wp.float64, "cubic")
    wp.compile_aot_module(k.module, device=None, arch=90, module_dir=str(tmp_path))
    assert any(f.endswith(".cubin") or f.endswith(".ptx") for f in os.listdir(tmp_path))
