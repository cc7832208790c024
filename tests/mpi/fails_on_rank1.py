"""A test scene that cannot be built on rank 1 (tests/test_mpi.py): the other ranks have gone on to the
first collective, and must not wait there forever."""
import os

from warpsph.errors import WarpsphError

HERE = os.path.dirname(os.path.abspath(__file__))


def scene(n=16):
    import importlib.util
    if os.environ.get("PMI_RANK", os.environ.get("OMPI_COMM_WORLD_RANK", "0")) == "1":
        raise WarpsphError("rank 1 cannot build this scene (a test of one rank failing)")
    spec = importlib.util.spec_from_file_location("contact", os.path.join(HERE, "contact.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.scene(n=n)
