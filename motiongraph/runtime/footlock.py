"""Foot locking: keep planted feet still with two-bone IK, and let go smoothly.

Per leg, the locker keeps a horizontal *correction* c (x, z; metres) that is added to the
leg's pivot (the toe by default, or the ankle) before IK:

- when a contact starts, the pivot's output place (input + c, so nothing jumps) is
  locked on the floor plane;
- while in contact, c = lock − input pivot, so the pivot stays put in x and z while its
  height follows the data. Two-bone IK on hip–knee–ankle moves the ankle by c, and the
  ankle's local rotation is set so the foot keeps its world orientation from the input;
- the lock is released when the contact ends or when |c| exceeds ``unlock_radius``.
  Then c decays to zero with a critically damped spring (Holden's
  ``decay_spring_implicit``), starting from its current velocity, so the foot leaves with
  no jump in position or velocity.

With c = 0 a leg is left as it is (no IK at all). A tick costs one single-pose FK
(:func:`fk_pose`, pointer jumping) plus, per corrected leg, one plain-float IK solve
(:func:`motiongraph.runtime.ik.two_bone_ik_scalar`) and 3×3 products on 9-tuples
(:mod:`motiongraph.core.mat3`).

Example: at 30 Hz, a figure whose whole pose slides forward 3 cm a frame while both
feet are flagged as planted keeps its feet still through frame 6 (18 cm behind the
input). At frame 7 the correction would be 21 cm, past the 0.2 m radius: the lock lets
go, and with ``blend_halflife=0.05`` the feet are within 1 mm of the input by frame 15.
On the way no step is longer than 9 cm, where a hard release would jump 21 cm at once
(the decay starts from the locked foot's zero speed).
"""

from __future__ import annotations

import itertools
import math
from typing import NamedTuple

import numpy as np

from motiongraph.core import quat
from motiongraph.core.mat3 import Mat3, mul, mul_vec, tmul, to_quat
from motiongraph.core.skeleton import Skeleton
from motiongraph.runtime.ik import REACH_MARGIN_M, two_bone_ik_scalar

#: The quadratic form of a unit quaternion's rotation matrix: ``R.ravel() = (q ⊗ q) @ M``.
_QUAD = np.zeros((16, 9))
for _r, _terms in enumerate(
    [
        [(0, 0, 1), (1, 1, 1), (2, 2, -1), (3, 3, -1)],  # w² + x² − y² − z²
        [(1, 2, 1), (2, 1, 1), (0, 3, -1), (3, 0, -1)],  # 2(xy − wz)
        [(1, 3, 1), (3, 1, 1), (0, 2, 1), (2, 0, 1)],  # 2(xz + wy)
        [(1, 2, 1), (2, 1, 1), (0, 3, 1), (3, 0, 1)],  # 2(xy + wz)
        [(0, 0, 1), (1, 1, -1), (2, 2, 1), (3, 3, -1)],  # w² − x² + y² − z²
        [(2, 3, 1), (3, 2, 1), (0, 1, -1), (1, 0, -1)],  # 2(yz − wx)
        [(1, 3, 1), (3, 1, 1), (0, 2, -1), (2, 0, -1)],  # 2(xz − wy)
        [(2, 3, 1), (3, 2, 1), (0, 1, 1), (1, 0, 1)],  # 2(yz + wx)
        [(0, 0, 1), (1, 1, -1), (2, 2, -1), (3, 3, 1)],  # w² − x² − y² + z²
    ]
):
    for _i, _j, _s in _terms:
        _QUAD[_i * 4 + _j, _r] = _s


def fk_pose(
    skeleton: Skeleton, root: np.ndarray, rotations: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Forward kinematics of one pose: world joint positions and rotation matrices.

    One vectorised quaternion → matrix conversion, then pointer jumping: each joint's
    4×4 transform is multiplied by its ancestor's 1, 2, 4, … levels up, so a skeleton of
    depth D takes ⌈log2(D + 1)⌉ batched matrix products rather than J small ones (the
    tables are :attr:`motiongraph.core.skeleton.Skeleton.ancestor_tables`).

    Parameters
    ----------
    skeleton : Skeleton
    root : (3,) metres
        World position of joint 0.
    rotations : (J, 4) local unit quaternions; the root's is in the world

    Returns
    -------
    positions : (J, 3) metres, world
    world_rots : (J, 3, 3) world rotation matrices
    """
    return _fk(_fk_template(skeleton), skeleton.ancestor_tables, root, rotations)


def _fk_template(skeleton: Skeleton) -> np.ndarray:
    """The constant part of :func:`fk_pose`'s transforms, to compute once per skeleton.

    Returns
    -------
    (J + 1, 4, 4) float64
        Row ``k < J``: zero rotation, the joint's offset as translation, 1 at ``[3, 3]``;
        row ``J``: the identity (the ancestor tables' "no ancestor" sentinel).
    """
    j = skeleton.num_joints
    t = np.zeros((j + 1, 4, 4))
    t[:j, :3, 3] = skeleton.offsets
    t[:, 3, 3] = 1.0
    t[j, :3, :3] = np.eye(3)
    return t


def _fk(template: np.ndarray, tables: tuple[np.ndarray, ...], root: np.ndarray,
        rotations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`fk_pose` from a :func:`_fk_template` and the skeleton's ancestor tables."""
    q = np.asarray(rotations, dtype=float)
    j = q.shape[0]
    norm2 = np.add.reduce(q * q, axis=-1)
    mats = ((q[:, :, None] * q[:, None, :]).reshape(j, 16) @ _QUAD) / norm2[:, None]
    t = template.copy()
    t[:j, :3, :3] = mats.reshape(j, 3, 3)
    t[0, :3, 3] = root
    for anc in tables:
        t = t[anc] @ t
    return t[:j, :3, 3], t[:j, :3, :3]


def _rows(joints: list[int]) -> slice | np.ndarray:
    """Index rows ``joints``: a slice when they are consecutive (a view, no gather)."""
    first = joints[0]
    if joints == list(range(first, first + len(joints))):
        return slice(first, first + len(joints))
    return np.array(joints, dtype=np.intp)


class _Leg(NamedTuple):
    parent: int  # the hip's parent
    hip: int
    knee: int
    ankle: int
    pivot: int  # the joint kept still: toe or ankle
    ankle_sub: np.ndarray  # the ankle and everything under it (moves rigidly)
    others: list[int]  # other joints under the hip or knee (FK again; none in CMU legs)
    # row indices for one NumPy read or write each (slices when the joints are a run)
    chain: slice | np.ndarray  # hip, knee, ankle
    mats: slice | np.ndarray  # the hip's parent, hip, knee, ankle
    ankle_rows: slice | np.ndarray  # ankle_sub


class FootLocker:
    """Per-tick foot locking for one character (it keeps state between calls).

    Parameters
    ----------
    skeleton : Skeleton
    leg_chains : (2, 5) int
        Hip, knee, ankle, toe and toe-tip joints of the left and right legs
        (:func:`motiongraph.core.contacts.leg_chains`, or the graph's ``leg_chains`` array).
    unlock_radius : float, metres
        A lock lets go when the locked pivot is farther than this (horizontally) from the
        input pivot (Holden's demo uses 0.2 m).
    blend_halflife : float, seconds
        Half-life of the critically damped decay of the correction after a release.
    pivot : {"toe", "ankle"}
        The joint that stays put while locked. The toe suits toe-based contacts
        (:func:`motiongraph.core.contacts.foot_contacts`): the heel may still roll up about it.
        With "ankle" the ankle stays put and the toe follows the foot's orientation.
    reach_margin : float, metres
        IK reach slack, see :func:`motiongraph.runtime.ik.two_bone_ik`.
    eps : float
        Corrections below this many metres (and their velocities, m/s) count as zero.

    Raises
    ------
    ValueError
        When ``leg_chains`` is not (2, 5), a chain is not a parent → child run of joints,
        or a parameter is out of range.
    """

    def __init__(
        self,
        skeleton: Skeleton,
        leg_chains: np.ndarray,
        unlock_radius: float = 0.2,
        blend_halflife: float = 0.05,
        pivot: str = "toe",
        reach_margin: float = REACH_MARGIN_M,
        eps: float = 1e-6,
    ) -> None:
        chains = np.asarray(leg_chains, dtype=np.int64)
        j = skeleton.num_joints
        if chains.shape != (2, 5):
            raise ValueError(f"leg_chains must be (2, 5) joint indices, got {chains.shape}")
        if np.any(chains < 1) or np.any(chains >= j):
            raise ValueError(f"leg_chains must index non-root joints 1..{j - 1}, got {chains}")
        for leg in chains:
            for parent, child in itertools.pairwise(leg.tolist()):
                if skeleton.parents[child] != parent:
                    raise ValueError(
                        f"leg chain {leg.tolist()}: joint {child} ({skeleton.names[child]}) "
                        f"is not a child of joint {parent} ({skeleton.names[parent]})"
                    )
        if pivot not in ("toe", "ankle"):
            raise ValueError(f"pivot must be 'toe' or 'ankle', got {pivot!r}")
        if not unlock_radius > 0 or not blend_halflife > 0:
            raise ValueError(
                f"unlock_radius and blend_halflife must be positive, got {unlock_radius} "
                f"and {blend_halflife}"
            )
        self.skeleton = skeleton
        self.leg_chains = chains
        self.unlock_radius = float(unlock_radius)
        self.blend_halflife = float(blend_halflife)
        self.pivot = pivot
        self.reach_margin = float(reach_margin)
        self.eps = float(eps)
        self._damping = 2.0 * math.log(2.0) / self.blend_halflife  # y of the decay
        self._legs = [self._leg_joints(leg) for leg in chains.tolist()]
        self._fk_template = _fk_template(skeleton)
        self._tables = skeleton.ancestor_tables
        self.reset()

    def _leg_joints(self, leg: list[int]) -> _Leg:
        """The joints one leg's correction touches."""
        parents = self.skeleton.parents
        hip, knee, ankle, toe = leg[:4]
        j = self.skeleton.num_joints
        sub: dict[int, set[int]] = {hip: {hip}, ankle: {ankle}}
        for k in range(1, j):
            for top in (hip, ankle):
                if int(parents[k]) in sub[top]:
                    sub[top].add(k)
        ankle_sub = np.array(sorted(sub[ankle]), dtype=np.int64)
        others = sorted(sub[hip] - sub[ankle] - {hip, knee})
        pivot = toe if self.pivot == "toe" else ankle
        par = int(parents[hip])
        return _Leg(par, hip, knee, ankle, pivot, ankle_sub, others, _rows([hip, knee, ankle]),
                    _rows([par, hip, knee, ankle]), _rows(ankle_sub.tolist()))

    def reset(self) -> None:
        """Forget all locks and corrections (e.g. after a teleport)."""
        self._contact = [False, False]
        self._locked = [False, False]
        self._lock = [[0.0, 0.0], [0.0, 0.0]]
        self._c = [[0.0, 0.0], [0.0, 0.0]]
        self._v = [[0.0, 0.0], [0.0, 0.0]]

    @property
    def locked(self) -> np.ndarray:
        """(2,) bool: which feet are locked now."""
        return np.array(self._locked)

    @property
    def corrections(self) -> np.ndarray:
        """(2, 3) metres: the horizontal offsets added to each leg's pivot (y is 0)."""
        return np.array([[c[0], 0.0, c[1]] for c in self._c])

    def apply(
        self, root: np.ndarray, rotations: np.ndarray, contacts: np.ndarray, dt: float,
        unlock_radius: float | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Lock planted feet in one pose and advance the locker by ``dt``.

        Parameters
        ----------
        root : (3,) metres, world position of the root
        rotations : (J, 4) local unit quaternions (the root's in the world)
        contacts : (2,) bool
            Whether the left and right feet are planted in this pose.
        dt : float, seconds since the previous call
        unlock_radius : float, optional
            This pose's release distance, metres (default: :attr:`unlock_radius`).

        Returns
        -------
        rotations : (J, 4)
            The input rotations with the hip, knee and ankle of corrected legs changed
            (a copy; the input is not modified).
        positions : (J, 3) metres
            World joint positions of the corrected pose.
        """
        positions, world = _fk(self._fk_template, self._tables, root, rotations)
        radius = self.unlock_radius if unlock_radius is None else float(unlock_radius)
        out_rot = None
        for side in (0, 1):
            p = positions[self._legs[side].pivot]
            cx, cz = self._update(side, bool(contacts[side]), float(p[0]), float(p[2]), dt,
                                  radius)
            if cx == 0.0 and cz == 0.0:
                continue
            if out_rot is None:
                out_rot = np.array(rotations, dtype=float, copy=True)
                positions = positions.copy()
            self._solve(side, positions, world, out_rot, cx, cz)
        return (np.array(rotations, dtype=float) if out_rot is None else out_rot), positions

    # -- per leg ---------------------------------------------------------------------------
    def _update(self, side: int, contact: bool, px: float, pz: float, dt: float,
                radius: float) -> tuple[float, float]:
        """Advance leg ``side``'s lock state; return its correction (x, z)."""
        c, v, lock = self._c[side], self._v[side], self._lock[side]
        if contact and not self._contact[side]:
            # lock where the pivot is drawn now (input + correction): no jump
            lock[0], lock[1] = px + c[0], pz + c[1]
            self._locked[side] = True
        elif self._locked[side] and not contact:
            self._locked[side] = False
        self._contact[side] = contact
        if self._locked[side]:
            nx, nz = lock[0] - px, lock[1] - pz
            if math.hypot(nx, nz) > radius:
                self._locked[side] = False
            else:
                if dt > 0:
                    v[0], v[1] = (nx - c[0]) / dt, (nz - c[1]) / dt
                c[0], c[1] = nx, nz
        if not self._locked[side] and dt > 0:
            # decay_spring_implicit: critically damped, from the current velocity
            y = self._damping
            e = math.exp(-y * dt)
            for k in (0, 1):
                j1 = v[k] + c[k] * y
                c[k], v[k] = e * (c[k] + j1 * dt), e * (v[k] - j1 * y * dt)
            if max(abs(c[0]), abs(c[1])) < self.eps and max(abs(v[0]), abs(v[1])) < self.eps:
                c[0] = c[1] = v[0] = v[1] = 0.0
        return c[0], c[1]

    def _solve(self, side: int, positions: np.ndarray, world: np.ndarray,
               out_rot: np.ndarray, cx: float, cz: float) -> None:
        """IK leg ``side`` so its ankle moves by (cx, 0, cz); update rotations, positions."""
        leg = self._legs[side]
        hip, knee = leg.hip, leg.knee
        # one NumPy read each of the joints' positions, world matrices and rotations
        a, b, c = positions[leg.chain].tolist()
        wp, wh, wk, wa = world[leg.mats].reshape(4, 9).tolist()
        target = (c[0] + cx, c[1], c[2] + cz)
        # pole: the knee's current offset from the hip → ankle line keeps its swivel; a
        # straight leg bends toward the root's forward (+Z of its frame)
        dx, dy, dz = c[0] - a[0], c[1] - a[1], c[2] - a[2]
        ux, uy, uz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
        k = (ux * dx + uy * dy + uz * dz) / max(dx * dx + dy * dy + dz * dz, 1e-18)
        pole = (ux - k * dx, uy - k * dy, uz - k * dz)
        if pole[0] * pole[0] + pole[1] * pole[1] + pole[2] * pole[2] < 1e-12:
            pole = tuple(world[0][:, 2].tolist())
        swing, hinge = two_bone_ik_scalar(
            a, b, c, target, pole, reach_margin=self.reach_margin
        )
        swing_hinge = mul(swing, hinge)
        wh1 = mul(swing, wh)
        wk1 = mul(swing_hinge, wk)
        qs = []
        for mat, old in zip((tmul(wp, wh1), tmul(wh1, wk1), tmul(wk1, wa)),
                            out_rot[leg.chain].tolist(), strict=True):
            q = to_quat(mat)
            if q[0] * old[0] + q[1] * old[1] + q[2] * old[2] + q[3] * old[3] < 0.0:
                q = (-q[0], -q[1], -q[2], -q[3])
            qs.append(q)
        out_rot[leg.chain] = qs
        knee1 = mul_vec(swing, (ux, uy, uz))
        vx, vy, vz = c[0] - b[0], c[1] - b[1], c[2] - b[2]
        lower = mul_vec(swing_hinge, (vx, vy, vz))
        positions[knee] = (a[0] + knee1[0], a[1] + knee1[1], a[2] + knee1[2])
        shift = (a[0] + knee1[0] + lower[0] - c[0], a[1] + knee1[1] + lower[1] - c[1],
                 a[2] + knee1[2] + lower[2] - c[2])
        positions[leg.ankle_rows] += shift
        if leg.others:
            self._refresh(leg.others, positions, world, out_rot, {hip: wh1, knee: wk1})

    def _refresh(self, joints: list[int], positions: np.ndarray, world: np.ndarray,
                 out_rot: np.ndarray, changed: dict[int, Mat3]) -> None:
        """FK for joints under the hip or knee that are not in the ankle's subtree."""
        parents = self.skeleton.parents
        offsets = self.skeleton.offsets
        mats = {k: np.array(m).reshape(3, 3) for k, m in changed.items()}
        for k in joints:
            p = int(parents[k])
            wp = mats[p] if p in mats else world[p]
            positions[k] = positions[p] + wp @ offsets[k]
            mats[k] = wp @ quat.to_matrix(out_rot[k])
