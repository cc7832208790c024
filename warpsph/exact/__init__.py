"""Reference solutions: exact Riemann solver, Sedov-Taylor blast, Noh implosion."""
from .riemann import RiemannSolution, exact_riemann  # noqa: F401
from .noh import noh, noh_shock_radius  # noqa: F401,E402
from .sedov import SedovSolution, sedov  # noqa: F401,E402
from .shocks import ObliqueShock, ReflectedShock, reflected_shock, theta_beta_mach  # noqa: F401,E402
