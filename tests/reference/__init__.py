r"""An independent reference for contacts anywhere: bending-energy minimisation (issue 16, "Tests").

For frictionless walls and a stuck clamp B the equilibrium of the planar inextensible elastica
is a minimiser of its bending energy, so the contact set can be found by an optimiser with no
notion of contact patterns. This package shares no code with ``elastica_nlp``: its geometry,
mechanics and solvers are written here (CasADi for derivatives, Ipopt and Newton for solving).
Conventions are the library's (docs/model.md, "Geometry" and "Equilibrium (eq. 6-9)"): dimensionless,
EI = 1, s the arc length from A, theta the tangent angle, M = theta', t = (cos theta, sin theta),
nu = (sin theta, -cos theta) the right normal, n = (F_x, F_y) the force of the part beyond s on
the part before, P = -n . t (compression), Q = -n . nu.

The problem
-----------
Minimise E = integral_0^L theta'^2/2 ds over the rod of length L = L_ref + Delta_l subject to
theta(0) = theta_A, theta(L) = theta_B, integral_0^L t ds = r_B - r_A and, for every s, both gaps
of r(s) >= 0 (:mod:`reference.geometry`).

Stage 1 (:mod:`reference.uniform`): a uniform mesh, the gaps >= 0 at every node, Ipopt. The active
set is the contact set. The values are second order but a point contact snaps onto a node, so
they are off by ~1e-4; stage 1 only names the contact set.

Stage 2 (:mod:`reference.refine`): for that contact set, free pieces between consecutive contacts,
each with theta on its own N + 1 Legendre-Gauss-Lobatto nodes of [s_k, s_k + l_k] (l_k unknown);
a point contact j is its wall parameter u_j, a line contact the parameters u_C, u_D of its ends
(the rod lies on the wall between them: theta follows the wall, its energy is the wall's
integral of kappa_w^2/2 and its length the wall's arc length). With D the LGL differentiation
matrix and w the weights,

    E_h = sum_k (1/l_k) w . (D theta_k)^2  +  sum_lines integral_{u_C}^{u_D} kappa_w^2/2 dw,

    g:  theta_0[0] = theta_A,  theta_K[N] = theta_B,
        r_start,k + (l_k/2) sum_i w_i t(theta_k,i) - r_end,k = 0          (each piece; lambda_k)
        t(theta) x t_w(u) = 0 at every piece end on a contact             (tangency)
        (2/l) (D theta)[end] = kappa_w(u) at both ends of a line contact    (M continuous)
        sum_k l_k + sum_lines (wall arc length) = L                         (nu_L)

with r_start,k, r_end,k the clamps or the wall points r_w(u) of the neighbouring contacts. The
energy of a degree-N theta is integrated exactly; the displacement quadrature is spectrally
accurate, so the values converge exponentially in N (tests/test_reference_energy.py). The KKT
point of E_h + lambda . g is found by Ipopt or Newton on the KKT system and polished by Newton to
round-off.

Forces from the multipliers
---------------------------
Stationarity in the nodes of piece k is the discrete form of theta'' = lambda_k . (-sin theta,
cos theta); the moment equation M' = F_x sin theta - F_y cos theta (Liu & Chen 2012, eq. 9) then
gives **n_k = -lambda_k**, constant on the free piece. Hence

    F_A = P(0) = -n_0 . t(theta_A),   Q_A = -n_0 . nu(theta_A),   M_A = (2/l_0) (D theta_0)[0],
    P_B = -n_K . t(theta_B),          Q_B = -n_K . nu(theta_B),   M_B = (2/l_K) (D theta_K)[N].

(The library reports at B the clamp's lateral reaction n . nu = -Q_B; |P_B|/|Q_B| is the same.)
A point contact's wall force is the jump f = n_k - n_(k+1) (n jumps by -f across it), R =
sw f . nu(theta_C) >= 0 with sw = +1 on the left wall and -1 on the right; frictionless, f . t
vanishes and so does the tangency multipliers' concentrated couple (the jump of M): both are
reported and are the discretisation error. On a line contact theta = theta_w, M = kappa_w and
Q = -kappa_w'; with P_C = -n_k . t(theta_C),

    R_C = sw (Q(C+) - Q(C-)) = sw (-kappa_w'(C) + n_k . nu_C),
    R_D = sw (Q(D+) - Q(D-)) = sw (-n_(k+1) . nu_D + kappa_w'(D)),
    q = -sw (kappa_w'' + P kappa_w),   P = P_C + (kappa_w^2 - kappa_C^2)/2

(docs/model.md, "Line contact on a general wall"); on an arc q is constant and P constant.

Stationarity in l_k gives, with dE_k/dl_k = -E_k/l_k and d(displacement)/dl_k = displacement/l_k,
nu_L = mean over piece k of (M^2/2 + n . t) = **H = M^2/2 - P**, the conserved quantity of a
frictionless rod, the same on every piece. By the envelope theorem dE/dL = -nu_L = -H =
F_A - M_A^2/2, the hand force; the tests check both.

Two traps, and what is done
---------------------------
- **The end of a line contact is degenerate for the energy.** Releasing the rod from the wall
  over a length da releases (M - kappa_w)^2/2 da, so the energy is cubic in the end's position
  and its second variation vanishes there: with the end free, u_C is determined to the square
  root of round-off only (2e-7 in M - kappa_w at any N). M continuity, which the minimiser
  satisfies, is imposed as a constraint instead; its multiplier vanishes to round-off. For the
  same reason the stability test (the second variation on the constraints' tangent space, against
  the quadrature mass matrix) holds the line ends fixed: the gap inequality holds them.
- **A point contact's system is singular where its curvature margin sw (kappa_w - M) vanishes**
  (moving the contact along the wall keeps position, tangency and curvature to first order). The
  point -> line transition is located on the line branch, regular through zero length, as the
  zero of the contact length; near zero length the line system has a second, spurious solution
  (shorter, higher energy), so the switch takes the admissible solution of least energy.

Sign check: on the paper's circle the free rod at Delta_l = 0 has F_A = 0, M = -2/(1 + eta) and
H = M^2/2; pushed, F_A > 0 and the first contact is a point on the outer (left) wall, at the
library's Delta_l to 1e-10 (tests/test_reference_energy.py).
"""

from __future__ import annotations

from .equilibrium import Contact, Equilibrium, FreePiece, Region
from .geometry import LEFT, RIGHT, Channel, Narrowing, Segment
from .path import DlMax, Event, Path, dl_max, events, follow
from .refine import SolveError
from .solve import solve
from .transitions import EventKind
from .uniform import UniformSolution, solve_uniform
from .vessel import Pose, Vessel, vessel_circle, vessel_s_bend, vessel_stenosis

__all__ = [
    "LEFT",
    "RIGHT",
    "Channel",
    "Contact",
    "DlMax",
    "Equilibrium",
    "Event",
    "EventKind",
    "FreePiece",
    "Narrowing",
    "Path",
    "Pose",
    "Region",
    "Segment",
    "SolveError",
    "UniformSolution",
    "Vessel",
    "dl_max",
    "events",
    "follow",
    "solve",
    "solve_uniform",
    "vessel_circle",
    "vessel_s_bend",
    "vessel_stenosis",
]
