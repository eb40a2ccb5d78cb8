"""Conventions used everywhere in motiongraph. They are stated here once.

Units
    Lengths are metres, angles are radians, times are seconds, unless a name says
    otherwise (``heading_deg``, ``*_cm``). File formats keep their own units on disk:
    ASF/AMC lengths are converted with the ASF ``:units length`` scale (see
    :mod:`motiongraph.mocap.asf`), and BVH files are centimetres unless told otherwise.

Axes
    Right-handed, **Y is up**, the floor is the plane y = 0. The character's
    forward direction at rest is +Z. Facing +Z with Y up, +X is the character's left.

Heading
    The facing yaw about +Y. In degrees for users (``heading_deg``), radians inside.
    Heading 0 faces +Z and heading 90° faces +X, i.e. the forward vector is
    ``(sin h, 0, cos h)``. A rotation by +h about +Y turns +Z towards +X, so heading
    and the yaw angle of :func:`motiongraph.core.quat.from_yaw` are the same number.

Quaternions
    Arrays of shape ``(..., 4)`` in **scalar-first** order ``(w, x, y, z)``, unit
    length, acting on column vectors: ``mul_vec(q, v)`` is ``q v q*``. ``mul(a, b)``
    applies ``b`` first, then ``a`` (like matrices ``A @ B``). Functions broadcast
    over leading axes. Where scipy is used its ``(x, y, z, w)`` order is converted at
    the call.

Euler angles
    An ``order`` string such as ``"xyz"`` lists axes in the order they are
    *applied* to a vector (extrinsic, fixed axes). ``"xyz"`` with angles (a, b, c)
    is the matrix Rz(c) @ Ry(b) @ Rx(a): X is applied first. This is the Acclaim
    (ASF/AMC) reading of ``dof rx ry rz``. A BVH ``CHANNELS ... Zrotation
    Xrotation Yrotation`` line is the matrix Rz @ Rx @ Ry, i.e. application order
    ``"yxz"``.

Shape letters
    F frames, J joints, C channels, N nodes (of the motion graph), E edges, K window
    length in frames, P points, T ticks. ``(F, J, 4)`` is F frames of J quaternions.

Skeleton
    Joints are ordered so that each parent comes before its children; the root is
    joint 0 with parent -1. A joint sits where its bone *starts* (where it rotates).
    End sites (the tips of leaf bones) are joints with no degrees of freedom, so the
    world positions of all J joints draw the whole figure as parent-to-child segments.

Time
    Frame f of a clip at ``fps`` frames per second is at t = f / fps. The first frame is
    at t = 0, so 120 frames at 120 Hz last 119/120 = 0.9917 s, not 1 s.
"""

#: Up axis index (Y).
UP = 1
#: Default BVH length unit, in metres (BVH files are usually centimetres).
BVH_DEFAULT_UNIT_M = 0.01
#: CMU's ASF length unit: one inch divided by the ASF ``length`` scale (0.45 for CMU).
INCH_M = 0.0254
