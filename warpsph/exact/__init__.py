"""Reference solutions: exact Riemann solver, Sedov-Taylor blast, Noh implosion."""
from .riemann import RiemannSolution, exact_riemann  # noqa: F401
from .noh import noh, noh_shock_radius  # noqa: F401,E402
from .sedov import SedovSolution, sedov  # noqa: F401,E402
from .shocks import (ObliqueShock, ReflectedShock, billig_standoff, biconvex_cp, normal_shock_p_ratio,  # noqa: F401,E402
                     prandtl_meyer, rayleigh_pitot, reflected_shock, shock_expansion_cp, theta_beta_mach)
