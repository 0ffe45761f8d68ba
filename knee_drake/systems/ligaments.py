"""The ligament Drake system: a vectorised ``LeafSystem`` applying the tensions of a list of
:class:`knee_drake.model.ligament_set.Bundle` (the law of :mod:`knee_drake.model.ligaments`,
taut-lengthening damping, optional wrap surfaces) to a ``MultibodyPlant``. Which bundles a
scenario has: :func:`knee_drake.model.ligament_resolve.resolve_ligaments`.
"""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from knee_drake.errors import KneeDrakeError
from knee_drake.laws.ligament import ligament_tension
from knee_drake.model.ligament_set import Bundle, bundle_arrays
from knee_drake.model.wrap_ellipsoid import wrap_ends

__all__ = ["LigamentSystem"]


# ---------------------------------------------------------------------------
# Drake system
# ---------------------------------------------------------------------------


class _LigamentState:
    """Cached per-context results (arrays of length n, SI) plus the force list."""

    __slots__ = ("length", "strain", "force", "rate", "spatial_forces")

    def __init__(self, n: int):
        self.length = np.zeros(n)
        self.strain = np.zeros(n)
        self.force = np.zeros(n)
        self.rate = np.zeros(n)
        self.spatial_forces = []


class LigamentSystem(LeafSystem):
    """Applies bundle tensions (Eq. 3.2 + taut-lengthening damping) to a plant.

    Inputs:  ``body_poses`` (list[RigidTransform], from
             ``plant.get_body_poses_output_port()``), ``body_spatial_velocities``
             (list[SpatialVelocity], from ``plant.get_body_spatial_velocities_output_port()``).
    Outputs: ``spatial_forces`` (list[ExternallyAppliedSpatialForce], to
             ``plant.get_applied_spatial_force_input_port()``), ``length`` (m),
             ``strain`` (-), ``force`` (N, total tension incl. damping),
             ``lengthening_rate`` (m/s); vectors ordered as ``bundle_names``; ``elements``
             (length, strain, force concatenated, 3n).

    The tension pulls body_b towards body_a along the line between the attachment
    points and body_a the opposite way. The forces of all bundles on one body are
    summed into one spatial force about that body's origin (equivalent to applying
    each at its attachment point; one ``ExternallyAppliedSpatialForce`` per body).
    All results are computed once per context in a cache entry.
    """

    def __init__(self, plant, bundles: list[Bundle], wraps: dict | None = None):
        super().__init__()
        bundles = list(bundles)
        wraps = dict(wraps or {})
        self.bundles = bundles
        self.bundle_names = [b.name for b in bundles]
        if len(set(self.bundle_names)) != len(self.bundle_names):
            raise KneeDrakeError("LigamentSystem: duplicate bundle names in "
                                 f"{self.bundle_names}")
        n = len(bundles)
        self._n = n
        body_index = {}
        for b in bundles:
            for body_name in (b.body_a, b.body_b):
                if body_name not in body_index:
                    if not plant.HasBodyNamed(body_name):
                        raise KneeDrakeError(f"bundle {b.name}: no body named "
                                             f"'{body_name}' in the plant")
                    body_index[body_name] = int(plant.GetBodyByName(body_name).index())
        # Unique bodies used, and per-bundle indices into that list.
        self._body_indices = np.array(sorted(set(body_index.values())), dtype=int)
        slot = {bi: k for k, bi in enumerate(self._body_indices)}
        self._ia = np.array([slot[body_index[b.body_a]] for b in bundles], dtype=int)
        self._ib = np.array([slot[body_index[b.body_b]] for b in bundles], dtype=int)
        self._pa, self._pb, self._slack, self._k1, self._k2, self._eps1, self._c = bundle_arrays(bundles)
        self._index = {name: i for i, name in enumerate(self.bundle_names)}
        # Precomputed arrays for the hot path (_calc_state). The 2n attachment points are
        # ordered: first the n on body_a, then the n on body_b; ``_slots`` is each point's body.
        k = len(self._body_indices)
        self._body_index_list = [int(bi) for bi in self._body_indices]
        self._slots = np.concatenate([self._ia, self._ib])
        self._points = np.concatenate([self._pa, self._pb])
        self._incidence = np.zeros((k, 2 * n))
        self._incidence[self._slots, np.arange(2 * n)] = 1.0
        # Per-body pose [R | p] (GetAsMatrix34) and spatial velocity [w, v] (get_coeffs), filled
        # with two pybind calls per body per step.
        self._X34 = np.zeros((k, 3, 4))
        self._V6 = np.zeros((k, 6))
        # Cross products without np.cross (slow for small n) or a 9-ufunc helper: with
        # a1 = a[[1, 2, 0]] and a2 = a[[2, 0, 1]], a x b = a1 * b2 - a2 * b1 (the same products
        # and differences, so bitwise the same as the component formula). The permuted copies
        # come with the per-point gather each step: the rows of R and p in the order
        # 0 1 2 | 1 2 0 | 2 0 1 give r = R p and its two permutations from one einsum, and the
        # velocity columns are gathered as [w1, w2, v]. The gathers use ndarray.take with
        # precomputed flat indices (several times faster than the equivalent multi-array fancy
        # indexing for these small arrays).
        rows9 = np.array([0, 1, 2, 1, 2, 0, 2, 0, 1])
        cols9 = np.array([1, 2, 0, 2, 0, 1, 3, 4, 5])
        S = self._slots
        self._take_X = S[:, None, None] * 12 + rows9[None, :, None] * 4 + np.arange(4)  # (2n, 9, 4)
        self._take_V = S[:, None] * 6 + cols9[None, :]  # (2n, 9)
        # Wrapped bundles (name -> wrap surface: wrap_ellipsoid.Ellipsoid or wrap_cylinder.Cylinder,
        # fixed to body_b or body_a): each step the path runs from the other body's point (the free
        # end) to the surface body's point, and the latter is replaced by the path's first tangent
        # point T1 (a point of the surface's body); the rest of the path (arc + last straight piece)
        # is added to the length. For a frictionless shortest path this is exact: the string pulls
        # the free end towards T1 and the surface's body the opposite way through T1, and dL/dt is
        # that of the segment to T1 with T1 fixed on its body (envelope theorem). ``_wrap_hint``
        # keeps each path's search hint (the ellipsoid's plane angle) for the next step.
        self._wraps = []
        for name, surface in wraps.items():
            if name not in self._index:
                raise KneeDrakeError(f"LigamentSystem: wrap for unknown bundle {name!r}")
            i = self._index[name]
            wrap_ends(bundles[i], surface)  # raises unless the surface is on one of the bundle's bodies
            # (bundle, surface, body slots of the free end and of the surface, their rows in _points)
            if surface.body == bundles[i].body_a:
                self._wraps.append((i, surface, int(self._ib[i]), int(self._ia[i]), n + i, i))
            else:
                self._wraps.append((i, surface, int(self._ia[i]), int(self._ib[i]), i, n + i))
        self._wrap_hint = {}
        # Bodies that receive a force (not the world); their output objects are reused.
        self._force_slots = [(j, bi) for j, bi in enumerate(self._body_index_list) if bi != 0]

        self._poses_port = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self._velocities_port = self.DeclareAbstractInputPort(
            "body_spatial_velocities", AbstractValue.Make([SpatialVelocity()]))
        self._cache = self.DeclareCacheEntry(
            "ligament_state",
            ValueProducer(allocate=lambda: AbstractValue.Make(_LigamentState(n)),
                          calc=self._calc_state),
            {self._poses_port.ticket(), self._velocities_port.ticket()})
        prereq = {self._cache.ticket()}
        self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_spatial_forces, prerequisites_of_calc=prereq)
        for port_name, attr in (("length", "length"), ("strain", "strain"),
                                ("force", "force"), ("lengthening_rate", "rate")):
            self.DeclareVectorOutputPort(
                port_name, BasicVector(n), self._make_vector_calc(attr),
                prerequisites_of_calc=prereq)
        # length (m), strain, force (N) in one vector (3n): one logger and one callback per sample
        self.DeclareVectorOutputPort("elements", BasicVector(3 * n), self._calc_elements, prerequisites_of_calc=prereq)

    # -- public helpers -------------------------------------------------
    def index(self, name: str) -> int:
        """Position of bundle ``name`` in the output vectors."""
        try:
            return self._index[name]
        except KeyError:
            raise KneeDrakeError(f"unknown bundle {name!r}; known: "
                                 f"{', '.join(self.bundle_names)}") from None

    def get_body_poses_input_port(self):
        return self._poses_port

    def get_body_spatial_velocities_input_port(self):
        return self._velocities_port

    def get_spatial_forces_output_port(self):
        return self.GetOutputPort("spatial_forces")

    def eval_state(self, context) -> _LigamentState:
        """The cached per-context results (length, strain, force, rate arrays). Its
        ``spatial_forces`` objects are the context's own and are updated in place at the next
        evaluation: copy them (or use the output port) to keep them."""
        return self._cache.Eval(context)

    # -- computation ----------------------------------------------------
    def _calc_state(self, context, abstract_value):
        # The hot path: once per time step. Python/numpy call overhead dominates for ~12
        # bundles, so the code minimises the number of numpy calls; every arithmetic operation
        # is the same (same operands, same order) as the plain formulation, so the results are
        # bitwise those of the straightforward implementation (checked on random states and
        # whole scenarios: benchmarks/force_system_profile.md).
        state = abstract_value.get_mutable_value()
        n = self._n
        if n == 0:  # the allocated state (empty arrays, no forces) is the answer
            return
        poses = self._poses_port.Eval(context)
        vels = self._velocities_port.Eval(context)
        X34 = self._X34
        V6 = self._V6
        for j, bi in enumerate(self._body_index_list):
            X34[j] = poses[bi].GetAsMatrix34()
            V6[j] = vels[bi].get_coeffs()
        # Per attachment point: [R | p] rows in the order 0 1 2 | 1 2 0 | 2 0 1 and [w1, w2, v].
        Xs = X34.take(self._take_X)  # (2n, 9, 4)
        Vs = V6.take(self._take_V)  # (2n, 9)
        points = self._points
        if self._wraps:
            points, extra = self._wrap_points(X34)
        r9 = np.einsum("mij,mj->mi", Xs[:, :, :3], points)  # [r, r1, r2], world
        r1 = r9[:, 3:6]
        r2 = r9[:, 6:9]
        pos9 = Xs[:, :, 3] + r9  # attachment points in world [pos, pos1, pos2]
        vel = Vs[:, 6:] + (Vs[:, 0:3] * r2 - Vs[:, 3:6] * r1)  # v + w x r
        d9 = pos9[:n] - pos9[n:]  # from the body_b point to the body_a point, [d, d1, d2]
        dv = vel[:n] - vel[n:]
        d = d9[:, :3]
        length = np.sqrt(np.einsum("ni,ni->n", d, d))
        u9 = d9 / np.maximum(length, 1e-12)[:, None]
        if self._wraps:
            length = length + extra
        rate = np.einsum("ni,ni->n", u9[:, :3], dv)
        tension, eps = ligament_tension(length, rate, self._slack, self._k1, self._k2, self._eps1, self._c)
        f9 = tension[:, None] * u9  # force on body_b (towards a) [f, f1, f2]; body_a gets -f
        fall9 = np.concatenate([-f9, f9])
        # incidence @ (2n, 3) as before (a C-contiguous operand: the same BLAS call).
        force_sum = self._incidence @ np.ascontiguousarray(fall9[:, :3])
        torque_sum = self._incidence @ (r1 * fall9[:, 6:9] - r2 * fall9[:, 3:6])  # sum r x f
        # One ExternallyAppliedSpatialForce per body, created once per context (this state
        # object is the context's cache value) and updated in place: the output port copies
        # them into a C++ vector, so nothing downstream holds on to these Python objects.
        forces = state.spatial_forces
        if len(forces) != len(self._force_slots):
            forces = []
            for j, bi in self._force_slots:
                ext = ExternallyAppliedSpatialForce()
                ext.body_index = BodyIndex(bi)
                ext.p_BoBq_B = np.zeros(3)
                forces.append(ext)
            state.spatial_forces = forces
        for ext, (j, _) in zip(forces, self._force_slots):
            ext.F_Bq_W = SpatialForce(torque_sum[j], force_sum[j])
        state.length = length
        state.strain = eps
        state.force = tension
        state.rate = rate

    def _wrap_points(self, X34):
        """Attachment points with each wrapped bundle's point on the wrap surface's body moved to
        the path's first tangent point, and the extra length (m) of each bundle beyond the segment
        from its free end to that point."""
        points = self._points.copy()
        extra = np.zeros(self._n)
        for i, surface, jf, js, free_row, fixed_row in self._wraps:
            Rf, tf, Rs, ts = X34[jf, :, :3], X34[jf, :, 3], X34[js, :, :3], X34[js, :, 3]
            p_from = Rs.T @ (Rf @ self._points[free_row] + tf - ts)  # free end, surface body's frame
            length, t1, _, hint = surface.wrap(p_from, self._points[fixed_row], self._wrap_hint.get(i))
            self._wrap_hint[i] = hint
            points[fixed_row] = t1
            extra[i] = length - float(np.linalg.norm(t1 - p_from))
        return points, extra

    def _calc_spatial_forces(self, context, output):
        output.set_value(self._cache.Eval(context).spatial_forces)

    def _calc_elements(self, context, output):
        st = self._cache.Eval(context)
        output.SetFromVector(np.concatenate([st.length, st.strain, st.force]))

    def _make_vector_calc(self, attr):
        def calc(context, output):
            output.SetFromVector(getattr(self._cache.Eval(context), attr))
        return calc
