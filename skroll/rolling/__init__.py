"""Free steady rolling of the viscoelastic tire on the drum (docs/model.md §2–§6, the algorithm §8).

One outer iteration, for the state x = (u, z) of the previous one, z = (u0, s, c_l, d_l):

1. strains at the points, in cylindrical components, marched along the point rows
   to the viscous strain e^v (``numerics.rows``);
2. the active set Ω_c = {g° − u_n > 0} and, per tread line, the entry angle φ0
   (``numerics.closure.entry_points``);
3. with Ω_c and e^v frozen the problem is linear, A u = r_a + Σ_j z_j r_j with

       A   = K(G + G*) + Cᵀ Wn C + T2ᵀ Wt T2 + T3ᵀ Wt T3,
       r_a = Cᵀ Wn g_shape + Bᵀ (dx 2G* e^v),  r_u0 = Cᵀ Wn,
       r_s = T2ᵀ Wt (φ − φ0),  r_c_l = T2ᵀ Wt 1_l,  r_d_l = T3ᵀ Wt 1_l,

   so u = u_a + U z, and z meets the load F1 = target, the torque M_t = 0 (lever
   arms of the previous iterate) and the closures c_l = u2(φ0_l), d_l = u3(φ0_l)
   (``numerics.closure.bordered_solve``).  A changes only with Ω_c, on one sparsity pattern;
   while Ω_c holds, the columns of U are reused (u_s = A⁻¹ T2ᵀ Wt φ − Σ_l φ0_l u_c_l)
   and an iteration costs one solve.  The start (u = 0, e^v = 0) takes c = d = 0 and
   solves for u0 and s only;
4. Anderson acceleration of x, stopped on its estimated error (``numerics.accelerate``).

With the implicit integrator, the iterations far from convergence (relative change
above ``rolling.explicit_until``) march with rk4 while rk4 stays inside its stability
interval (else the march is redone implicitly, and implicit it stays); the iterations
that decide convergence are implicit, so the converged state is the implicit one.

The package: ``driver`` (the scene resolved, the κ continuation, the attempts), ``iteration``
(the outer fixed point), ``policies`` (its stage, integrator, pinning and divergence rules),
``step`` (one iteration: the march and the frozen-set solve), ``state`` (the records and setup).
"""

from .driver import SINGLE_THREAD_MAX_DOFS, solve_rolling
from .iteration import RollingNotConverged
from .state import rubber_at_points

__all__ = ["RollingNotConverged", "SINGLE_THREAD_MAX_DOFS", "rubber_at_points", "solve_rolling"]
