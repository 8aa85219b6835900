"""The project's one test of a singular leg, and the 3x3 algebra it needs (numpy only).

A leg's foot Jacobian J (3, 3) [m/rad] is *singular* when |det J| is not above
``SINGULAR_JACOBIAN_RTOL`` times the product of its column norms (Hadamard's bound on
|det J|): the ratio is scale-free, so a leg of any size, a stretched leg (a column
nearly in the span of the others) and a folded one are judged alike. The allocation
package (where a torque objective's minimiser may not be unique, so its rule for singular
legs applies: the least force among the minimisers, docs/allocation.md) and the dynamics
package (stance joint rates q-dot = J^-1 p-dot need a regular leg) both use it, so they
judge a posture alike.
"""

from __future__ import annotations

import numpy as np

__all__ = ["SINGULAR_JACOBIAN_RTOL", "determinant_ratios", "determinants",
           "first_singular", "singular_jacobians"]

#: |det J| not above this fraction of the product of J's column norms is a singular leg
SINGULAR_JACOBIAN_RTOL = 1e-9

#: indices P, Q, R, S (3 each, one after the other) into a 3x3 matrix's entries (a, b, c,
#: d, e, f, g, h, i), row-major: the cofactors of its first row are m[P_k] m[Q_k] -
#: m[R_k] m[S_k] (e i - f h, f g - d i, d h - e g)
_COFACTOR_INDEX = np.array([4, 5, 3, 8, 6, 7, 5, 3, 4, 7, 8, 6])


def determinants(matrices: np.ndarray) -> np.ndarray:
    """det M (...,) of ``matrices`` (..., 3, 3): the first row times its cofactors, from
    one gather of the entries and three products, so a single instant costs a few numpy
    calls and a trajectory stays vectorised."""
    entries = matrices.reshape(*matrices.shape[:-2], 9)
    gathered = entries[..., _COFACTOR_INDEX]
    cofactors = gathered[..., :3] * gathered[..., 3:6] - gathered[..., 6:9] * gathered[..., 9:]
    first_row = entries[..., :3] * cofactors
    return first_row[..., 0] + first_row[..., 1] + first_row[..., 2]


def determinant_ratios(jacobians: np.ndarray) -> np.ndarray:
    """|det J| over the product of J's column norms (...,) for ``jacobians`` (..., 3, 3):
    1 for orthogonal columns, 0 for a singular J; 0 too for a zero column or a NaN entry."""
    column_norms = np.sqrt((jacobians * jacobians).sum(axis=-2))
    bound = column_norms[..., 0] * column_norms[..., 1] * column_norms[..., 2]
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.abs(determinants(jacobians)) / bound
    return np.where(ratio >= 0.0, ratio, 0.0)  # NaN (0/0, a NaN entry) -> 0


def singular_jacobians(jacobians: np.ndarray) -> np.ndarray:
    """True where a Jacobian of ``jacobians`` (..., 3, 3) is singular: its
    :func:`determinant_ratios` not above ``SINGULAR_JACOBIAN_RTOL`` (a zero column, a
    NaN entry count as singular). A bool array of the lead shape."""
    return determinant_ratios(jacobians) <= SINGULAR_JACOBIAN_RTOL


def first_singular(jacobians: np.ndarray, mask: np.ndarray | None = None
                   ) -> tuple[str, str] | None:
    """None if no Jacobian of ``jacobians`` (..., 3, 3) (where ``mask``, if given) is
    singular; else the first one's index and its conditioning, as text for the caller's
    message: ("1", "det J = 2.1e-14, 3.0e-10 of its column-norm product 7.0e-05;
    condition number 4.2e+09"), the index a tuple for more than one lead axis."""
    singular = singular_jacobians(jacobians)
    if mask is not None:
        singular &= mask
    if not singular.any():
        return None
    where = tuple(int(i) for i in np.argwhere(singular)[0])
    J = jacobians[where]
    det, ratio = float(determinants(J)), float(determinant_ratios(J))
    bound = float(np.prod(np.linalg.norm(J, axis=0)))
    condition = float(np.linalg.cond(J)) if np.isfinite(J).all() else np.nan
    return (str(where if len(where) > 1 else where[0]),
            f"det J = {det:.3e}, {ratio:.3e} of its column-norm product {bound:.3e}; "
            f"condition number {condition:.3e}")
