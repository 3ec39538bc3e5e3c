"""The Hessian of the Lagrangian for wrapping muscle paths: exact but for the path curvature.

The exact Hessian of a DMOCC problem with wrapping paths needs third derivatives of the path
length (the discrete muscle forces are ``-F dl/dq``); CasADi builds them in about a minute and
7 GB for 8 steps of ``shelf`` (measured), which rules them out, and a limited-memory Hessian
does not converge in minutes. This Hessian keeps every term exactly (the rigid-body
mechanics, the Hill curves and activations, the criteria) except those of the second and
third derivatives of the path lengths: it is the Hessian of the same NLP with the lengths
replaced by their linearisation ``l(q) ~ l(qbar) - W(qbar)^T (q - qbar)`` and
``W = -(dl/dq)^T`` held at ``qbar``, evaluated at ``qbar = q``. Constraints, objective,
gradient and Jacobian stay exact; only Ipopt's Newton model loses the path curvature (a
Gauss-Newton treatment of the geometry).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from biooc.transcription.dmocc import Transcription, transcribe


def frozen_path_hessian(tr: Transcription) -> ca.Function:
    """``hess_lag`` for ``casadi.nlpsol`` (inputs x, p, lam_f, lam_g; output the upper
    triangle of the Hessian of ``lam_f f + lam_g^T g / g_scale``) of the NLP ``tr``, exact
    except for the curvature of the muscle paths (module docstring)."""
    frozen = transcribe(tr.problem, symbolic="MX", frozen_paths=True)
    scale = np.ones(frozen.g.shape[0]) if frozen.g_scale is None else frozen.g_scale
    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", frozen.g.shape[0])
    lagrangian = lam_f * frozen.f + ca.dot(lam_g, frozen.g / ca.DM(scale))
    hess = ca.triu(ca.hessian(lagrangian, frozen.x)[0])
    at = ca.Function("hess_frozen", [frozen.x, frozen.xbar, lam_f, lam_g], [hess])
    x = ca.MX.sym("x", frozen.x.shape[0])
    p = ca.MX.sym("p", 0)
    return ca.Function(
        "nlp_hess_l",
        [x, p, lam_f, lam_g],
        [at(x, x, lam_f, lam_g)],
        ["x", "p", "lam_f", "lam_g"],
        ["triu_hess_gamma_x_x"],
    )
