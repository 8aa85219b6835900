"""Turn an :class:`AllocationProblem` into the :class:`~allocation.solvers.QP` of a QP
allocator, in preallocated buffers.

Variables x = F = (F_1, ..., F_n) [N]. The objective is an
:class:`~footforce.allocation.objectives.Objective`'s quadratic: P = blockdiag(H_i),
q = (g_1, ..., g_n) (its constant does not move the minimiser).

The objective is the problem's (each foot's block times its ``foot_weights``, where it
has them) plus alpha/2 ||F||^2 and, where the problem has ``previous_forces``,
beta/2 ||F - F_prev||^2, with alpha = force_weight x m and beta = smoothing x m, m the
objective's mean Hessian diagonal (so the weights do not depend on its units).

Rows: equilibrium C F = W (hard; with fewer than three feet, or collinear feet, its
independent combinations in the metric diag(S) of the wrench weights, and the wrench's
part they leave out as ``QP.wrench_gap``) -- or, soft, the term
w/2 (C F - W)^T diag(S) (C F - W) added to the objective with w = wrench_weight x m --;
fz_min <= F_i . n_i <= fz_max; the
friction pyramid |F_i . t1_i|, |F_i . t2_i| <= mu_e,i F_i . n_i (or the exact cone S_i F
in SOC(3)) in each foot's contact frame (:mod:`~footforce.allocation.constraints`);
torque limits free - lim <= B F <= free + lim. The friction model is the problem's
``cone``, or the form's default where it has none. The buffers of each shape (n, the
kind of friction rows, limits present, equality rows) are built once; the normal and
friction rows and the fz bounds are rewritten only when mu, the normals, the friction
model or the bounds change, so on the hot path (qp-force, hard, pyramid) only C and W
are written per call.

The QP is built normalised (:func:`~footforce.allocation.solvers.base.normalise`: each
row divided by its largest entry, x in the unit ``QP.x_scale``, the objective by its
Hessian's largest diagonal entry) in the buffers themselves: the constant rows are
stored divided once, with their bounds; per call only the rows that change (C and W,
the torque rows B and their bounds) are divided, and every bound by the unit of x in
one product. The full C's force rows are identity blocks (largest entry 1) and its
moment rows are divided by the lever arm, the feet's largest |coordinate| [m] (at
least each moment row's largest entry, and one pass over the feet instead of one over
C), so the moments of W are divided into forces. :meth:`QPForm.unscaled` gives the
same QP in the problem's units.

**Singular legs** (:meth:`~footforce.allocation.objectives.Objective.singular`: a
torque objective over a stretched leg, whose block H_i is singular) get two terms in
the normalised QP, where P's largest diagonal entry is 1: the equality rows' own
penalty 1/2 ||E x - b||^2 (zero wherever E x = b holds, so the minimiser is the same;
it makes P positive definite wherever the minimiser is unique, so DAQP's Cholesky and
every backend see a strictly convex QP) and the ridge delta/2 ||F_i||^2 on each singular
leg's forces, delta = ``SINGULAR_RIDGE`` times the objective's largest Hessian diagonal
entry h (foot weights included; not the soft term's), which picks the least force among
the minimisers where they are not unique (the rule of
:mod:`~footforce.allocation.objectives`). The ridge costs at most delta/2 ||F_s||^2 of
the objective (F_s the rule's forces on the singular legs): the answer's J is within
that of the optimum, 1e-9 of h/2 ||F_s||^2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from footforce.allocation.constraints import (
    block_diagonal_index,
    cone_matrices,
    contact_frames,
    diagonal_blocks,
    pyramid_blocks,
    pyramid_faces,
    torque_bounds,
)
from footforce.allocation.objectives import Objective
from footforce.allocation.problem import AllocationProblem, QPStructure, reachable_part
from footforce.allocation.solvers import QP
from footforce.allocation.solvers.base import (add_equality_penalty, normalised_cones, reach,
                                               row_norms, unit_of_x)

_MAX_TEMPLATES = 32
#: the ridge on a singular leg's forces, relative to the normalised Hessian's largest
#: diagonal entry (1): see the module
SINGULAR_RIDGE = 1e-9
#: the lever arm of feet all at the origin (their moment rows are zero) [m]
_TINY_LEVER = 1e-300
#: the default contact normal (+z of the problem frame)
_UP = np.array([0.0, 0.0, 1.0])
_UP.flags.writeable = False


@dataclass(slots=True)
class _Template:
    qp: QP  # normalised; qp.bounds = unit / qp.x_scale
    unit: np.ndarray  # (2, rows): the bounds divided by their rows' largest entries
    norms: np.ndarray  # (rows,): each row's largest entry (what its row was divided by)
    cost: float  # d, the objective's largest Hessian diagonal entry (P = d qp.P)
    constant_reach: float  # the normal-force rows' reach (a fixed fz_min > 0 asks for it)
    eq_scale: np.ndarray  # (6,): what the full C's rows are multiplied by (1, 1 / lever)
    tau_rows: np.ndarray | None  # (n, 3, 3): B's blocks in qp.A, a writable view
    tau_slice: slice | None
    normal_blocks: np.ndarray  # (n, 1, 3): the normal rows' blocks in qp.A, a writable view
    friction_blocks: np.ndarray | None  # (n, 4, 3): the pyramid rows' blocks (None: no pyramid)
    structure: QPStructure | None = None  # the problem structure its mu / fz rows are written for
    cone: str | None = None  # the friction model its friction rows are written for
    lever: float = 0.0  # the full C's feet's largest |coordinate| [m] (0: not full)
    ridge: float = 0.0  # a singular leg's ridge in qp.P (SINGULAR_RIDGE h / d)


class QPForm:
    """Builds the QP of one objective / friction model / equilibrium mode.

    Parameters: ``objective`` an :class:`Objective`; ``cone`` "pyramid" | "inner-pyramid"
    | "cone", the friction model of problems whose ``cone`` is None; ``soft`` wrench
    tracking instead of the equality; ``wrench_weight`` w relative to the objective's mean
    Hessian diagonal (soft only); ``wrench_weights`` S (6,) > 0, the per-axis metric of
    the wrench (the soft term's, and the hard equilibrium's where the wrench is out of
    reach); ``force_weight`` alpha and ``smoothing`` beta >= 0, relative to the same mean
    diagonal (see the module).

    The returned QP's buffers are reused by the next ``build`` call of the same
    structure: a backend must not keep them.
    """

    def __init__(self, objective: Objective, cone: str, soft: bool, wrench_weight: float,
                 wrench_weights: np.ndarray | None = None, force_weight: float = 0.0,
                 smoothing: float = 0.0) -> None:
        self.objective, self.cone, self.soft = objective, cone, soft
        self.wrench_weight, self.force_weight, self.smoothing = (wrench_weight, force_weight,
                                                                 smoothing)
        self.wrench_weights = np.ones(6) if wrench_weights is None else wrench_weights
        self._root_weights = np.sqrt(self.wrench_weights)
        self._templates: dict[tuple, _Template] = {}
        self._last: _Template | None = None

    def build(self, problem: AllocationProblem, independent_rows: bool = False,
              cone: str | None = None) -> QP:
        """The normalised QP of ``problem`` (the caller has checked it against the
        objective: :meth:`Objective.check`), under the friction model ``cone``, or by
        default its own: ``problem.cone``, else this form's ``cone``; its x times
        ``x_scale`` is F [N].

        The hard equilibrium is C F = W itself for three or more feet -- the hot path,
        no rank test -- and, for fewer feet or with ``independent_rows`` (the retry after
        a failed solve: collinear feet make rows of C dependent, which stalls
        active-set solvers), its independent combinations (:meth:`_reachable`: the
        wrench's projection in the metric diag(S) met exactly), with the part of the
        wrench they leave out as ``QP.wrench_gap`` [N or N m]. For the soft equilibrium
        both are the same QP.

        A template whose objective is fixed (P and q written once) stops being so for
        good on the first problem with ``foot_weights`` or (with smoothing)
        ``previous_forces``: from then on P and q are written on every call, so neither
        the template nor a backend's workspace of its shape keeps a stale objective.
        """
        C, W, structure = problem.equilibrium_matrix(), problem.wrench, problem.structure
        n_eq = 0 if self.soft else 6
        if n_eq and (independent_rows or structure.n_feet < 3):
            C, W, gap = self._reachable(C, W)
            n_eq = len(C)
        n, cone = structure.n_feet, cone or problem.cone or self.cone
        # the shapes; mu, the normals and the fz bounds are data
        rows = None if structure.mu is None else cone == "cone"
        full = n_eq == 6 and C is problem.equilibrium_matrix()
        key = (n, rows, structure.has_torque_limits, n_eq, full)
        template = self._templates.get(key) or self._new_template(key, problem)
        if template.cone != cone or (template.structure is not structure
                                     and template.structure != structure):  # not the last call's
            self._write_constants(template, problem, cone)
        self._last = template
        qp, unit = template.qp, template.unit
        s = template.constant_reach
        if full:  # force rows: identity blocks, written once; moment rows / the lever arm
            feet = np.abs(problem.feet.ravel())
            lever = template.lever = max(feet[feet.argmax()], _TINY_LEVER)
            np.multiply(C[3:], 1.0 / lever, out=qp.A[3:6])
            per_row = template.eq_scale
            per_row[3:] = 1.0 / lever
            w = W * per_row
        elif n_eq:
            norms = template.norms[:n_eq] = row_norms(C)
            np.divide(C, norms[:, None], out=qp.A[:n_eq])
            w = W / norms
            if n_eq < 6:
                qp.wrench_gap = gap
        if n_eq:
            unit[:, :n_eq] = w
            np.abs(w, out=w)
            s = max(s, w[w.argmax()])
        if template.tau_rows is not None:
            s = max(s, self._torque_rows(template, problem))
        if qp.fixed_objective and (problem.foot_weights is not None or (
                self.smoothing and problem.previous_forces is not None)):
            qp.fixed_objective = False  # for good (see above)
        if not qp.fixed_objective:
            s = max(s, self._objective(problem, template))
        s = unit_of_x(s)
        np.multiply(unit, 1.0 / s, out=qp.bounds)
        if not qp.fixed_objective:
            qp.q *= 1.0 / s
            singular = self.objective.singular(problem)
            if singular is not None and singular.any():
                self._singular_terms(qp, singular, template.ridge)
        qp.x_scale = s
        return qp

    @staticmethod
    def _singular_terms(qp: QP, singular: np.ndarray, ridge: float) -> None:
        """Add the module's two terms for singular legs (``singular`` (n,) bool) to the
        normalised ``qp``: the equality rows' penalty and ``ridge`` on those legs."""
        add_equality_penalty(qp.P, qp.q, qp)
        legs = np.flatnonzero(np.repeat(singular, 3))
        qp.P[legs, legs] += ridge

    def unscaled(self, problem: AllocationProblem) -> QP:
        """The QP of ``problem`` in its own units (x = F [N]), as new arrays: the one
        :meth:`build` gives, undone."""
        qp = self.build(problem)
        template, s = self._last, qp.x_scale
        norms = template.norms.copy()
        if qp.n_eq == 6 and template.lever:  # the full C's moment rows
            norms[3:6] = template.lever
        unit = template.unit * norms
        return QP(P=qp.P * template.cost, q=qp.q * (template.cost * s),
                  A=qp.A * norms[:, None], l=unit[0], u=unit[1], n_eq=qp.n_eq,
                  soc=qp.soc, fixed_objective=qp.fixed_objective, wrench_gap=qp.wrench_gap)

    @staticmethod
    def _torque_rows(template: _Template, problem: AllocationProblem) -> float:
        """Write the torque rows B (divided) and their unit bounds, in place (views of
        the template's buffers: no fancy index, no temporaries but |B|); their reach."""
        tau = template.tau_slice
        B = problem.contact_map()  # (n, 3, 3): row j of foot i is B_i[j]
        norms = template.norms[tau]  # (3n,), a view
        block_norms = row_norms(B, out=norms.reshape(B.shape[:2]))
        np.divide(B, block_norms[..., None], out=template.tau_rows)
        unit = torque_bounds(problem, out=template.unit[:, tau])
        unit /= norms
        return reach(unit)

    def _reachable(self, C: np.ndarray, W: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """The independent rows (R C, R W) of the equilibrium and the part of the wrench
        they leave out, ||W - P W||_inf [N or N m] (0 where W is in reach): R and P W of
        :func:`~footforce.allocation.problem.reachable_part` in this form's wrench
        weights' metric."""
        rows, left_out = reachable_part(C, W, self._root_weights)
        return rows @ C, rows @ W, float(np.abs(left_out).max())

    def _objective(self, problem: AllocationProblem, template: _Template) -> float:
        """Write P and q (the module's objective; the off-diagonal blocks are zero but
        for the soft term, which uses the full C and W) divided by d, P's largest
        diagonal entry (q is still to be divided by the unit of x); |q|_inf / d."""
        qp, n = template.qp, problem.n_feet
        hessian, linear, _ = self.objective.weighted(problem.foot_weights).quadratic(problem)
        qp.P[:] = 0.0  # the soft term and a singular leg's terms fill the off-diagonal blocks
        qp.P[block_diagonal_index(n)] = hessian
        if linear is None:
            qp.q[:] = 0.0
        else:
            qp.q[:] = linear.ravel()
        mean = np.trace(qp.P) / (3 * n)  # m, the objective's mean Hessian diagonal
        previous = problem.previous_forces if self.smoothing else None
        ridge = self.force_weight + (0.0 if previous is None else self.smoothing)
        if ridge:
            qp.P[np.diag_indices(3 * n)] += ridge * mean
        if previous is not None:
            qp.q -= (self.smoothing * mean) * previous.ravel()
        if self.soft:
            C = problem.equilibrium_matrix()
            CS = C.T * (self.wrench_weight * mean * self.wrench_weights)  # w C^T diag(S)
            qp.P += CS @ C
            qp.q -= CS @ problem.wrench
        diagonal = qp.P.diagonal()
        d = template.cost = float(diagonal[diagonal.argmax()])
        template.ridge = SINGULAR_RIDGE * float(np.max(hessian.diagonal(0, -2, -1))) / d
        qp.P *= 1.0 / d
        qp.q *= 1.0 / d
        return float(np.abs(qp.q).max())

    def _new_template(self, key: tuple, problem: AllocationProblem) -> _Template:
        """Buffers for one shape of QP (rows: equilibrium, normal forces, friction
        pyramid, torque limits), P and q of a fixed objective written from ``problem``;
        mu and the fz bounds are written by _write_constants."""
        n, cones, has_limits, n_eq, full = key
        m = 3 * n
        blocks = [np.zeros((n_eq, m)), np.zeros((n, m))]
        lower, upper = [np.zeros(n_eq), np.zeros(n)], [np.zeros(n_eq), np.zeros(n)]
        if cones is False:  # pyramid rows (None: no friction; True: second-order cones)
            blocks.append(np.zeros((4 * n, m)))
            lower.append(np.full(4 * n, -np.inf))
            upper.append(np.zeros(4 * n))
        tau_slice = None
        if has_limits:
            start = sum(len(b) for b in blocks)
            tau_slice = slice(start, start + m)
            blocks.append(np.zeros((m, m)))
            lower.append(np.zeros(m))
            upper.append(np.zeros(m))
        fixed = self.objective.fixed and not self.soft
        A = np.vstack(blocks)
        qp = QP(P=np.zeros((m, m)), q=np.zeros(m), A=A, l=np.concatenate(lower),
                u=np.concatenate(upper), n_eq=n_eq, fixed_objective=fixed)
        tau_rows = None if tau_slice is None else diagonal_blocks(qp.A[tau_slice])
        friction = None if cones is not False else diagonal_blocks(qp.A[n_eq + n:n_eq + 5 * n], 4)
        template = _Template(qp, qp.bounds.copy(), np.ones(len(A)), 1.0, 0.0, np.ones(6),
                             tau_rows, tau_slice, diagonal_blocks(qp.A[n_eq:n_eq + n], 1),
                             friction)
        if full:
            qp.A[:3] = problem.equilibrium_matrix()[:3]  # [I ... I]
        if fixed:
            self._objective(problem, template)
        if len(self._templates) >= _MAX_TEMPLATES:
            self._templates.clear()
        self._templates[key] = template
        return template

    def _write_constants(self, template: _Template, problem: AllocationProblem,
                         cone: str) -> None:
        """Write the rows and bounds that depend on the contact model (mu, normals,
        ``cone``) and the fz bounds [N] (scalars or per foot), divided by their rows'
        largest entries. Where only the fz bounds changed (a load ramp: one foot's bound
        moves every call), only the normal rows' bounds are written."""
        n, qp, unit, norms = problem.n_feet, template.qp, template.unit, template.norms
        normal = slice(qp.n_eq, qp.n_eq + n)
        structure, old = problem.structure, template.structure  # n, limits: the key's
        if (old is None or template.cone != cone
                or (old.mu, old.normals) != (structure.mu, structure.normals)):
            self._write_contact(template, problem, cone)
        unit[0, normal], unit[1, normal] = problem.fz_min, problem.fz_max
        unit[:, normal] /= norms[normal]
        template.constant_reach = reach(unit[:, normal])
        template.structure, template.cone = structure, cone

    @staticmethod
    def _write_contact(template: _Template, problem: AllocationProblem, cone: str) -> None:
        """Write the rows that depend on the contact model: each foot's normal row and
        friction rows of ``cone`` (the pyramid's) into their diagonal blocks of qp.A,
        divided by their largest entries, or the exact cone's matrices S_i (each divided
        by its largest entry). Only the blocks are written (the rest stays zero), so new
        normals every call (a trunk-frame problem) cost a few products, not new rows."""
        n, qp, norms = problem.n_feet, template.qp, template.norms
        normal, friction = slice(qp.n_eq, qp.n_eq + n), slice(qp.n_eq + n, qp.n_eq + 5 * n)
        shared = _shared_normal(problem)
        if shared is not None:  # one normal under every foot: one foot's blocks, broadcast
            frame = contact_frames(shared)
            _write_blocks(frame[2:], template.normal_blocks, norms[normal])
        else:
            normals = (np.broadcast_to(_UP, (n, 3)) if problem.normals is None
                       else problem.normals)[:, None, :]
            _write_blocks(normals, template.normal_blocks, norms[normal])
        if problem.mu is not None and cone == "cone":
            qp.soc = normalised_cones(cone_matrices(problem))
        elif problem.mu is not None:
            blocks = (pyramid_faces(problem.mu, cone) @ frame if shared is not None
                      else pyramid_blocks(problem, cone))
            _write_blocks(blocks, template.friction_blocks, norms[friction])


def _shared_normal(problem: AllocationProblem) -> np.ndarray | None:
    """The one normal (3,) of every foot of ``problem`` (given, one mu), or None: the
    structure key holds the normals' bytes, so equal rows are one comparison."""
    raw = problem.structure.normals
    if not raw or not isinstance(problem.mu, float) or raw != raw[:24] * problem.n_feet:
        return None
    return problem.normals[0]


def _write_blocks(blocks: np.ndarray, view: np.ndarray, norms: np.ndarray) -> None:
    """Write ``blocks`` (n, k, 3), or one foot's (k, 3) for every foot, divided by each
    row's largest |entry| into ``view`` (n, k, 3: the rows' diagonal blocks) and those
    entries into ``norms`` (k n,), in place."""
    row = row_norms(blocks)
    norms.reshape(view.shape[:2])[:] = row
    np.divide(blocks, row[..., None], out=view)
