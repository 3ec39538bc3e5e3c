"""The muscle examples of Maas (2014) sec. 6.1.1.5 as library functions returning time series,
apart from the library: the model (:mod:`.three_component`), the point mass (:mod:`.point_mass`)
and the arm (:mod:`.arm`) with their integrators (:mod:`.integrators`), their scenario files
(:mod:`.scenario`), result files (:mod:`.result`, :mod:`.data`), checks (:mod:`.checks`) and
report pages (:mod:`.figures`, :mod:`.pages`).

E1 (eqs. (6.11)-(6.16), Figs. 6.3-6.10): a point mass ``m`` at height ``q`` (m, up) hangs on
the three-component rat muscle through a gearing factor ``G``; the muscle length is
``l_m = l_m0 - G q``, so the muscle force acts on the mass as ``G F_m`` and
``L = m qdot^2/2 - m g q``. The mass starts at rest in static equilibrium on the
pre-activated muscle (``F_m = m g / G`` with A = A0, fv = 1); then the stimulus (6.4) starts.

E2 (eq. (6.18), Figs. 6.11-6.14): an arm (one homogeneous cylinder) on a spherical shoulder
joint at the origin, lifted against gravity by the rat muscle scaled in force, on a straight
line from a fixed origin on the trunk to an insertion on the arm; one contraction over 1 s
(E2a) or a square-wave stimulus (E2b). The geometry is ours (see :class:`ArmLift`).

Integrators: ``variational`` (discrete Euler-Lagrange equations with the midpoint
potential (4.2), the muscle force as discrete force (6.23)-(6.24), the CC length by the
trapezoidal rule (6.10); per step Newton's method on (q_n+1 or u_n+1, dl_CC,n+1) with
the exact CasADi Jacobian) and ``rk4`` (fixed step), ``dop853``, ``radau`` (scipy, adaptive,
sampled at the nodes) on the ODE ``(q, qdot, dl_CC)`` in minimal coordinates.

Energy check (6.13)-(6.16), the same quadrature for every integrator: with the node forces
F_n, the interval force ``Fbar_n = (F_n + F_n+1)/2`` and the muscle work of a step
``W_n+1 = Fbar_n (l_m,n - l_m,n+1)`` (= ``G Fbar_n (q_n+1 - q_n)`` in E1),
``Echec_n+1 = E_n+1 - E_n - W_n+1`` and ``Eerr = 100 Echec / W`` (%). Fbar_n is exactly the
force of the variational scheme's discrete forces, so for E1 (constant mass, linear
potential) its Echec vanishes identically; for the ODE integrators the quadrature is a
second order rule on their node values. As a second, quadrature-free measure the ODE runs
carry the work as a state (``W' = -F_m dl_m/dt``), ``echec_state = Delta E - Delta W``.

Angular momentum check (6.18), about the shoulder: ``Lchec_n+1 = L_n+1 - L_n -
dt/2 [T_g(q_n) + T_g(q_n+1) + Fbar_n (t_m(q_n) + t_m(q_n+1))]`` with the gravity moment
T_g and the moment t_m of a unit muscle tension, again the moments the variational scheme's
discrete forces impose (discrete Noether theorem), evaluated on every integrator's nodes.
"""
