"""Reference solutions: exact Riemann solver, Sedov-Taylor blast, Noh implosion."""
from .riemann import RiemannSolution, exact_riemann  # noqa: F401
from .noh import noh, noh_shock_radius  # noqa: F401,E402
from .sedov import SedovSolution, sedov  # noqa: F401,E402
from .shocks import (ObliqueShock, ReflectedShock, biconvex_cp, prandtl_meyer, reflected_shock,  # noqa: F401,E402
                     rayleigh_pitot, shock_expansion_cp, theta_beta_mach)
