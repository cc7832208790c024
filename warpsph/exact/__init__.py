"""Reference solutions: exact Riemann solver, Sedov-Taylor blast, Noh implosion."""
from .riemann import RiemannSolution, exact_riemann  # noqa: F401
